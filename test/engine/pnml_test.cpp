#include "gannet/engine/pnml.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "gannet/engine/analyser.hpp"

namespace gannet::engine {
namespace {

std::string doc(const std::string& body, const std::string& type = "http://www.pnml.org/version-2009/grammar/ptnet") {
  return "<?xml version=\"1.0\"?>\n<pnml xmlns=\"http://www.pnml.org/version-2009/grammar/pnml\">\n"
         "<net id=\"n\" type=\"" + type + "\">\n" + body + "\n</net>\n</pnml>\n";
}

/// Parses and expects a PnmlError whose message contains `needle`, returning it.
PnmlError parse_error(const std::string& text, const std::string& needle) {
  try {
    (void)read_pnml_string(text, "mission.pnml");
  } catch (const PnmlError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    EXPECT_EQ(e.file(), "mission.pnml");
    return e;
  }
  ADD_FAILURE() << "no error for: " << text;
  return PnmlError("", 0, 0, "");
}

TEST(Pnml, ReadsPlacesTransitionsArcsWeightsAndMarkings) {
  const Net net = read_pnml_string(doc(R"(
    <name><text>demo</text></name>
    <page id="pg">
      <place id="p1"><name><text>Start</text></name><initialMarking><text> 3 </text></initialMarking>
        <graphics><position x="1" y="2"/></graphics></place>
      <place id="p2"/>
      <transition id="t1"><name><text>Go</text></name></transition>
      <arc id="a1" source="p1" target="t1"><inscription><text>2</text></inscription></arc>
      <arc id="a2" source="t1" target="p2"/>
      <toolspecific tool="other" version="9"><anything/></toolspecific>
    </page>)"));
  ASSERT_EQ(net.place_count(), 2u);
  ASSERT_EQ(net.transition_count(), 1u);
  EXPECT_EQ(net.place(0).name, "Start");
  EXPECT_EQ(net.place(0).initial, 3u);
  EXPECT_EQ(net.place(1).initial, 0u);
  EXPECT_EQ(net.transition(0).inputs, (std::vector<Arc>{{0, 2}}));
  EXPECT_EQ(net.transition(0).outputs, (std::vector<Arc>{{1, 1}}));
  EXPECT_TRUE(net.is_plain_pt());
}

TEST(Pnml, ReadsNestedPagesAndReferenceNodes) {
  const Net net = read_pnml_string(doc(R"(
    <page id="outer">
      <place id="p"><initialMarking><text>1</text></initialMarking></place>
      <page id="inner">
        <referencePlace id="rp" ref="p"/>
        <referencePlace id="rrp" ref="rp"/>
        <transition id="t"/>
        <referenceTransition id="rt" ref="t"/>
        <arc id="a" source="rrp" target="rt"/>
      </page>
    </page>)"));
  EXPECT_EQ(net.place_count(), 1u);
  EXPECT_EQ(net.transition(0).inputs, (std::vector<Arc>{{0, 1}}));
}

TEST(Pnml, ReadsMarkingsAndWeightsBeyond32Bits) {
  const Net net = read_pnml_string(doc(R"(<page id="g">
      <place id="p"><initialMarking><text>18446744073709551615</text></initialMarking></place>
      <transition id="t"/>
      <arc id="a" source="p" target="t"><inscription><text>8589934592</text></inscription></arc></page>)"));
  EXPECT_EQ(net.place(0).initial, 18446744073709551615ull);
  EXPECT_EQ(net.transition(0).inputs[0].weight, 8589934592ull);
}

TEST(Pnml, WriteThenReadRoundTripsEveryFeature) {
  NetBuilder b("round trip");
  const PlaceId p = b.add_place("p", 2, "Pool"), q = b.add_place("q"), r = b.add_place("r", 1);
  const TransitionId t = b.add_transition("t", 3, "Take");
  b.add_input(t, p, 2);
  b.add_output(t, q, 5);
  b.add_read(t, r, 1);
  b.add_inhibitor(t, q, 7);
  b.set_event(t, "step1.done");
  b.set_guard(t, "inside_geofence");
  b.add_action(t, "start_guidance");
  b.add_action(t, "log & <notify>");
  const Net net = b.build();
  std::ostringstream out;
  write_pnml(net, out);
  const Net back = read_pnml_string(out.str());
  ASSERT_EQ(back.place_count(), 3u);
  EXPECT_EQ(back.place(p).name, "Pool");
  EXPECT_EQ(back.place(p).initial, 2u);
  const Transition& bt = back.transition(0);
  EXPECT_EQ(bt.id, "t");
  EXPECT_EQ(bt.priority, 3);
  EXPECT_EQ(bt.inputs, net.transition(t).inputs);
  EXPECT_EQ(bt.outputs, net.transition(t).outputs);
  EXPECT_EQ(bt.reads, net.transition(t).reads);
  EXPECT_EQ(bt.inhibitors, net.transition(t).inhibitors);
  EXPECT_EQ(back.label(bt.event), "step1.done");
  EXPECT_EQ(back.label(bt.guard), "inside_geofence");
  ASSERT_EQ(bt.actions.size(), 2u);
  EXPECT_EQ(back.label(bt.actions[1]), "log & <notify>");
}

TEST(Pnml, RoundTripPreservesAnalysisOfAContestNet) {
  const auto file = std::filesystem::path(GANNET_SHARED_DIR) / "mcc/models/Philosophers-PT-000005.pnml";
  const Net net = read_pnml_file(file);
  std::ostringstream out;
  write_pnml(net, out);
  const Net back = read_pnml_string(out.str());
  EXPECT_EQ(analyse(back).states, analyse(net).states);
}

TEST(Pnml, DotShowsMarkingAndArcKinds) {
  NetBuilder b("n");
  const PlaceId p = b.add_place("p", 1), q = b.add_place("q");
  const TransitionId t = b.add_transition("t");
  b.add_input(t, p, 2);
  b.add_read(t, q);
  b.add_inhibitor(t, q, 3);
  b.set_event(t, "go");
  const Net net = b.build();
  std::ostringstream out;
  const std::vector<Tokens> marking{0, 4};
  write_dot(net, out, marking);
  const std::string dot = out.str();
  EXPECT_NE(dot.find("digraph \"n\""), std::string::npos);
  EXPECT_NE(dot.find("\"p:q\" [shape=circle, label=\"q\\n4\", style=filled, fillcolor=gold]"), std::string::npos) << dot;
  EXPECT_NE(dot.find("\"p:p\" -> \"t:t\" [label=\"2\"]"), std::string::npos) << dot;
  EXPECT_NE(dot.find("arrowhead=odot, label=\"3\""), std::string::npos) << dot;
  EXPECT_NE(dot.find("style=dashed"), std::string::npos);
  EXPECT_NE(dot.find("?go"), std::string::npos);
}

TEST(PnmlErrors, MalformedXmlNamesLineAndColumn) {
  const PnmlError e = parse_error("<pnml>\n  <net id=\"n\">\n    <place id=\"p\">\n  </net>\n</pnml>", "malformed XML");
  EXPECT_EQ(e.line(), 4u);
  EXPECT_GT(e.column(), 0u);
}

TEST(PnmlErrors, MissingRootOrNet) {
  parse_error("<notpnml/>", "no <pnml> root element");
  parse_error("<pnml></pnml>", "contains no <net>");
}

TEST(PnmlErrors, UnsupportedNetType) {
  parse_error(doc("<page id='g'/>", "http://www.pnml.org/version-2009/grammar/symmetricnet"), "unsupported net type");
}

TEST(PnmlErrors, MissingAndDuplicateIds) {
  const PnmlError e = parse_error(doc("<page id='g'>\n<place/>\n</page>"), "<place> has no id attribute");
  EXPECT_EQ(e.line(), 5u);
  parse_error(doc("<page id='g'><place id='x'/><transition id='x'/></page>"), "duplicate id 'x'");
}

TEST(PnmlErrors, BadNumbers) {
  parse_error(doc("<page id='g'><place id='p'><initialMarking><text>-1</text></initialMarking></place></page>"),
              "initial marking must be a non-negative integer, found '-1'");
  parse_error(doc("<page id='g'><place id='p'><initialMarking><text>two</text></initialMarking></place></page>"),
              "found 'two'");
  parse_error(doc("<page id='g'><place id='p'><initialMarking><text>18446744073709551616</text></initialMarking></place></page>"),
              "exceeds 2^64-1");
  parse_error(doc("<page id='g'><place id='p'/><transition id='t'/><arc id='a' source='p' target='t'>"
                  "<inscription><text>1.5</text></inscription></arc></page>"),
              "arc inscription must be a non-negative integer, found '1.5'");
}

TEST(PnmlErrors, BadArcs) {
  parse_error(doc("<page id='g'><place id='p'/><arc id='a' source='p' target='nowhere'/></page>"),
              "arc 'a' refers to unknown node 'nowhere'");
  parse_error(doc("<page id='g'><place id='p'/><place id='q'/><arc id='a' source='p' target='q'/></page>"),
              "must connect a place and a transition");
  parse_error(doc("<page id='g'><place id='p'/><arc id='a' source='p'/></page>"), "needs source and target");
  parse_error(doc("<page id='g'><place id='p'/><transition id='t'/><arc id='a' source='p' target='t'>"
                  "<toolspecific tool='gannet' version='1'><kind>sideways</kind></toolspecific></arc></page>"),
              "unknown gannet kind 'sideways'");
  parse_error(doc("<page id='g'><place id='p'/><transition id='t'/><arc id='a' source='t' target='p'>"
                  "<toolspecific tool='gannet' version='1'><kind>read</kind></toolspecific></arc></page>"),
              "read arcs must go from a place to a transition");
}

TEST(PnmlErrors, BadReferences) {
  parse_error(doc("<page id='g'><transition id='t'/><referencePlace id='r' ref='t'/></page>"), "which is no place");
  parse_error(doc("<page id='g'><referencePlace id='r1' ref='r2'/><referencePlace id='r2' ref='r1'/></page>"),
              "reference cycle");
}

TEST(PnmlErrors, OtherToolsBlocksAreIgnoredButOursAreChecked) {
  EXPECT_NO_THROW(read_pnml_string(doc("<page id='g'><transition id='t'><toolspecific tool='tina'>"
                                       "<priority>high</priority></toolspecific></transition></page>")));
  parse_error(doc("<page id='g'><transition id='t'><toolspecific tool='gannet' version='1'>"
                  "<priority>high</priority></toolspecific></transition></page>"),
              "priority must be an integer, found 'high'");
}

TEST(PnmlErrors, MissingFileIsAnErrorNotACrash) {
  try {
    (void)read_pnml_file("/nonexistent/net.pnml");
    FAIL();
  } catch (const PnmlError& e) {
    EXPECT_STREQ(e.what(), "/nonexistent/net.pnml: cannot open file");
  }
}

TEST(PnmlErrors, TruncatedFilesNeverCrash) {
  // Every prefix of a valid document either parses or raises PnmlError.
  const auto file = std::filesystem::path(GANNET_SHARED_DIR) / "mcc/models/ERK-PT-000001.pnml";
  std::ifstream in(file);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  ASSERT_FALSE(text.empty());
  for (std::size_t n = 0; n < text.size(); n += 97) {
    try {
      (void)read_pnml_string(text.substr(0, n));
    } catch (const PnmlError&) {
    }
  }
}

}  // namespace
}  // namespace gannet::engine
