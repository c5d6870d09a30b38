#include "gannet/engine/pnml.hpp"

#include <pugixml.hpp>

#include <charconv>
#include <fstream>
#include <ostream>
#include <sstream>
#include <unordered_map>
#include <vector>

namespace gannet::engine {

PnmlError::PnmlError(std::string file, std::size_t line, std::size_t column, std::string message)
    : std::runtime_error([&] {
        std::string w = file;
        if (line > 0) w += ":" + std::to_string(line) + ":" + std::to_string(column);
        return w + ": " + message;
      }()),
      file_(std::move(file)),
      line_(line),
      column_(column),
      message_(std::move(message)) {}

namespace {

constexpr std::string_view kTool = "gannet";

class Reader {
 public:
  Reader(std::string_view doc, std::string_view source) : doc_(doc), source_(source) {}

  Net read() {
    pugi::xml_document xml;
    const pugi::xml_parse_result parsed =
        xml.load_buffer(doc_.data(), doc_.size(), pugi::parse_default, pugi::encoding_utf8);
    if (!parsed) fail_at(static_cast<std::size_t>(parsed.offset), std::string("malformed XML: ") + parsed.description());
    const pugi::xml_node root = xml.child("pnml");
    if (!root) fail_at(0, "no <pnml> root element");
    const pugi::xml_node net = root.child("net");
    if (!net) fail(root, "<pnml> contains no <net>");
    const std::string type = net.attribute("type").as_string();
    if (!type.empty() && type.find("ptnet") == std::string::npos)
      fail(net, "unsupported net type '" + type + "': only place/transition nets (ptnet) are supported");
    NetBuilder builder(net.attribute("id").as_string());
    builder_ = &builder;

    collect_nodes(net);
    for (const pugi::xml_node& ref : references_) resolve(ref);
    for (const pugi::xml_node& arc : arcs_) add_arc(arc);
    for (const auto& [t, node] : transition_nodes_) apply_transition_tools(t, node);
    return builder.build();
  }

 private:
  [[noreturn]] void fail_at(std::size_t offset, const std::string& message) const {
    std::size_t line = 1, col = 1;
    for (std::size_t i = 0; i < offset && i < doc_.size(); ++i) {
      if (doc_[i] == '\n') {
        ++line;
        col = 1;
      } else {
        ++col;
      }
    }
    throw PnmlError(std::string(source_), line, col, message);
  }
  [[noreturn]] void fail(const pugi::xml_node& node, const std::string& message) const {
    fail_at(static_cast<std::size_t>(std::max<std::ptrdiff_t>(0, node.offset_debug())), message);
  }

  std::string required_id(const pugi::xml_node& node) const {
    const std::string id = node.attribute("id").as_string();
    if (id.empty()) fail(node, "<" + std::string(node.name()) + "> has no id attribute");
    return id;
  }

  static std::string text_of(const pugi::xml_node& node) {
    std::string s = node.child("text").text().as_string();
    const auto b = s.find_first_not_of(" \t\r\n");
    if (b == std::string::npos) return {};
    const auto e = s.find_last_not_of(" \t\r\n");
    return s.substr(b, e - b + 1);
  }

  Tokens number(const pugi::xml_node& node, const char* what) const {
    const std::string s = text_of(node);
    Tokens v = 0;
    const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || ec == std::errc::invalid_argument || p != s.data() + s.size())
      fail(node, std::string(what) + " must be a non-negative integer, found '" + s + "'");
    if (ec == std::errc::result_out_of_range) fail(node, std::string(what) + " '" + s + "' exceeds 2^64-1");
    return v;
  }

  void claim(const pugi::xml_node& node, const std::string& id) {
    if (!ids_.emplace(id, node).second) fail(node, "duplicate id '" + id + "'");
  }

  void collect_nodes(const pugi::xml_node& container) {
    for (const pugi::xml_node& n : container.children()) {
      const std::string_view name = n.name();
      if (name == "page") {
        claim(n, required_id(n));
        collect_nodes(n);
      } else if (name == "place") {
        const std::string id = required_id(n);
        claim(n, id);
        Tokens initial = 0;
        if (const auto m = n.child("initialMarking")) initial = number(m, "initial marking");
        places_[id] = builder_->add_place(id, initial, text_of(n.child("name")));
      } else if (name == "transition") {
        const std::string id = required_id(n);
        claim(n, id);
        const TransitionId t = builder_->add_transition(id, 0, text_of(n.child("name")));
        transitions_[id] = t;
        transition_nodes_.emplace_back(t, n);
      } else if (name == "referencePlace" || name == "referenceTransition") {
        claim(n, required_id(n));
        references_.push_back(n);
      } else if (name == "arc") {
        claim(n, required_id(n));
        arcs_.push_back(n);
      }
      // name, graphics, toolspecific and unknown elements are ignored.
    }
  }

  // A reference node stands for the node its `ref` names (possibly via other references).
  void resolve(const pugi::xml_node& ref) {
    const bool is_place = std::string_view(ref.name()) == "referencePlace";
    std::string target = ref.attribute("ref").as_string();
    for (int hops = 0; hops < 1000; ++hops) {
      if (target.empty()) fail(ref, "reference node has no ref attribute");
      if (is_place && places_.count(target)) {
        places_[ref.attribute("id").as_string()] = places_[target];
        return;
      }
      if (!is_place && transitions_.count(target)) {
        transitions_[ref.attribute("id").as_string()] = transitions_[target];
        return;
      }
      auto it = ids_.find(target);
      if (it == ids_.end() || std::string_view(it->second.name()) != ref.name())
        fail(ref, std::string(ref.name()) + " refers to '" + target + "', which is no " +
                      (is_place ? "place" : "transition"));
      target = it->second.attribute("ref").as_string();
    }
    fail(ref, "reference cycle");
  }

  void add_arc(const pugi::xml_node& arc) {
    const std::string id = arc.attribute("id").as_string();
    const std::string source = arc.attribute("source").as_string();
    const std::string target = arc.attribute("target").as_string();
    if (source.empty() || target.empty()) fail(arc, "arc '" + id + "' needs source and target attributes");
    Tokens weight = 1;
    if (const auto ins = arc.child("inscription")) weight = number(ins, "arc inscription");
    std::string kind = "normal";
    for (const auto& tool : arc.children("toolspecific"))
      if (tool.attribute("tool").as_string() == kTool)
        if (const auto k = tool.child("kind")) kind = k.text().as_string();

    auto place = [&](const std::string& s) -> std::optional<PlaceId> {
      auto it = places_.find(s);
      return it == places_.end() ? std::nullopt : std::optional<PlaceId>(it->second);
    };
    auto transition = [&](const std::string& s) -> std::optional<TransitionId> {
      auto it = transitions_.find(s);
      return it == transitions_.end() ? std::nullopt : std::optional<TransitionId>(it->second);
    };
    for (const std::string& end : {source, target})
      if (!place(end) && !transition(end)) fail(arc, "arc '" + id + "' refers to unknown node '" + end + "'");

    if (auto p = place(source); p && transition(target)) {
      const TransitionId t = *transition(target);
      if (kind == "normal")
        builder_->add_input(t, *p, weight);
      else if (kind == "read")
        builder_->add_read(t, *p, weight);
      else if (kind == "inhibitor") {
        if (weight == 0) fail(arc, "inhibitor arc '" + id + "' must have weight >= 1");
        builder_->add_inhibitor(t, *p, weight);
      } else {
        fail(arc, "arc '" + id + "' has unknown gannet kind '" + kind + "' (expected normal, read or inhibitor)");
      }
    } else if (auto t2 = transition(source); t2 && place(target)) {
      if (kind != "normal") fail(arc, "arc '" + id + "': " + kind + " arcs must go from a place to a transition");
      builder_->add_output(*t2, *place(target), weight);
    } else {
      fail(arc, "arc '" + id + "' must connect a place and a transition, found '" + source + "' -> '" + target + "'");
    }
  }

  void apply_transition_tools(TransitionId t, const pugi::xml_node& node) {
    for (const auto& tool : node.children("toolspecific")) {
      if (tool.attribute("tool").as_string() != kTool) continue;
      for (const auto& e : tool.children()) {
        const std::string_view name = e.name();
        const std::string value = e.text().as_string();
        if (name == "priority") {
          std::int32_t prio = 0;
          const auto [p, ec] = std::from_chars(value.data(), value.data() + value.size(), prio);
          if (ec != std::errc() || p != value.data() + value.size())
            fail(e, "priority must be an integer, found '" + value + "'");
          builder_->set_priority(t, prio);
        } else if (name == "event" || name == "guard" || name == "action") {
          if (value.empty()) fail(e, "empty <" + std::string(name) + ">");
          if (name == "event")
            builder_->set_event(t, value);
          else if (name == "guard")
            builder_->set_guard(t, value);
          else
            builder_->add_action(t, value);
        }
      }
    }
  }

  std::string_view doc_;
  std::string_view source_;
  NetBuilder* builder_ = nullptr;
  std::unordered_map<std::string, pugi::xml_node> ids_;
  std::unordered_map<std::string, PlaceId> places_;
  std::unordered_map<std::string, TransitionId> transitions_;
  std::vector<std::pair<TransitionId, pugi::xml_node>> transition_nodes_;
  std::vector<pugi::xml_node> references_;
  std::vector<pugi::xml_node> arcs_;
};

}  // namespace

Net read_pnml_string(std::string_view document, std::string_view source_name) {
  return Reader(document, source_name).read();
}

Net read_pnml_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw PnmlError(path.string(), 0, 0, "cannot open file");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw PnmlError(path.string(), 0, 0, "read error");
  const std::string doc = ss.str();
  return Reader(doc, path.string()).read();
}

void write_pnml(const Net& net, std::ostream& out) {
  pugi::xml_document xml;
  auto decl = xml.append_child(pugi::node_declaration);
  decl.append_attribute("version") = "1.0";
  decl.append_attribute("encoding") = "UTF-8";
  auto root = xml.append_child("pnml");
  root.append_attribute("xmlns") = "http://www.pnml.org/version-2009/grammar/pnml";
  auto n = root.append_child("net");
  n.append_attribute("id") = net.name().empty() ? "net" : std::string(net.name()).c_str();
  n.append_attribute("type") = "http://www.pnml.org/version-2009/grammar/ptnet";
  n.append_child("name").append_child("text").text() = net.name().empty() ? "net" : std::string(net.name()).c_str();
  auto page = n.append_child("page");
  page.append_attribute("id") = "page0";
  for (const Place& p : net.places()) {
    auto e = page.append_child("place");
    e.append_attribute("id") = p.id.c_str();
    if (!p.name.empty()) e.append_child("name").append_child("text").text() = p.name.c_str();
    if (p.initial != 0)
      e.append_child("initialMarking").append_child("text").text() = std::to_string(p.initial).c_str();
  }
  for (const Transition& t : net.transitions()) {
    auto e = page.append_child("transition");
    e.append_attribute("id") = t.id.c_str();
    if (!t.name.empty()) e.append_child("name").append_child("text").text() = t.name.c_str();
    if (t.priority != 0 || !t.unconditional() || !t.actions.empty()) {
      auto tool = e.append_child("toolspecific");
      tool.append_attribute("tool") = "gannet";
      tool.append_attribute("version") = "1";
      if (t.priority != 0) tool.append_child("priority").text() = std::to_string(t.priority).c_str();
      if (t.event != kNoLabel) tool.append_child("event").text() = std::string(net.label(t.event)).c_str();
      if (t.guard != kNoLabel) tool.append_child("guard").text() = std::string(net.label(t.guard)).c_str();
      for (LabelId a : t.actions) tool.append_child("action").text() = std::string(net.label(a)).c_str();
    }
  }
  std::size_t arc_no = 0;
  auto arc = [&](const std::string& src, const std::string& dst, Tokens w, const char* kind) {
    auto e = page.append_child("arc");
    const std::string id = std::string("a").append(std::to_string(arc_no++));
    e.append_attribute("id") = id.c_str();
    e.append_attribute("source") = src.c_str();
    e.append_attribute("target") = dst.c_str();
    if (w != 1) e.append_child("inscription").append_child("text").text() = std::to_string(w).c_str();
    if (kind != nullptr) {
      auto tool = e.append_child("toolspecific");
      tool.append_attribute("tool") = "gannet";
      tool.append_attribute("version") = "1";
      tool.append_child("kind").text() = kind;
    }
  };
  for (const Transition& t : net.transitions()) {
    for (const Arc& a : t.inputs) arc(net.place(a.place).id, t.id, a.weight, nullptr);
    for (const Arc& a : t.outputs) arc(t.id, net.place(a.place).id, a.weight, nullptr);
    for (const Arc& a : t.reads) arc(net.place(a.place).id, t.id, a.weight, "read");
    for (const Arc& a : t.inhibitors) arc(net.place(a.place).id, t.id, a.weight, "inhibitor");
  }
  xml.save(out, "  ");
}

namespace {
// Escapes text for a DOT string (labels add their own "\\n" line breaks afterwards).
std::string dot_escape(std::string_view s) {
  std::string q;
  for (char c : s) {
    if (c == '"' || c == '\\') q += '\\';
    q += c;
  }
  return q;
}
std::string in_quotes(const std::string& escaped) {
  std::string q(1, '"');
  q += escaped;
  q += '"';
  return q;
}
std::string dot_quote(std::string_view s) { return in_quotes(dot_escape(s)); }
}  // namespace

void write_dot(const Net& net, std::ostream& out, std::span<const Tokens> marking) {
  const bool marked = marking.size() == net.place_count();
  out << "digraph " << dot_quote(net.name().empty() ? "net" : net.name()) << " {\n  rankdir=LR;\n";
  for (PlaceId p = 0; p < net.place_count(); ++p) {
    const Place& pl = net.place(p);
    const Tokens m = marked ? marking[p] : pl.initial;
    std::string label = dot_escape(pl.name.empty() ? pl.id : pl.name);
    if (m != 0) label += "\\n" + std::to_string(m);
    out << "  " << dot_quote("p:" + pl.id) << " [shape=circle, label=" << in_quotes(label);
    if (m != 0) out << ", style=filled, fillcolor=" << (marked ? "gold" : "lightgrey");
    out << "];\n";
  }
  for (const Transition& t : net.transitions()) {
    std::string label = dot_escape(t.name.empty() ? t.id : t.name);
    if (t.event != kNoLabel) label += "\\n?" + dot_escape(net.label(t.event));
    if (t.guard != kNoLabel) label += "\\n[" + dot_escape(net.label(t.guard)) + "]";
    if (t.priority != 0) label += "\\nprio " + std::to_string(t.priority);
    out << "  " << dot_quote("t:" + t.id) << " [shape=box, label=" << in_quotes(label) << "];\n";
  }
  auto label = [](Tokens w) { return w == 1 ? std::string() : "label=\"" + std::to_string(w) + "\""; };
  auto with = [](std::string a, const std::string& b) { return b.empty() ? a : (a.empty() ? b : a + ", " + b); };
  for (const Transition& t : net.transitions()) {
    const std::string tid = dot_quote("t:" + t.id);
    auto edge = [&](const std::string& from, const std::string& to, const std::string& attrs) {
      out << "  " << from << " -> " << to << " [" << attrs << "];\n";
    };
    for (const Arc& a : t.inputs) edge(dot_quote("p:" + net.place(a.place).id), tid, label(a.weight));
    for (const Arc& a : t.outputs) edge(tid, dot_quote("p:" + net.place(a.place).id), label(a.weight));
    for (const Arc& a : t.reads)
      edge(dot_quote("p:" + net.place(a.place).id), tid, with("style=dashed, arrowhead=none", label(a.weight)));
    for (const Arc& a : t.inhibitors)
      edge(dot_quote("p:" + net.place(a.place).id), tid, with("arrowhead=odot", label(a.weight)));
  }
  out << "}\n";
}

}  // namespace gannet::engine
