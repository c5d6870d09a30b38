#pragma once
// Collision avoidance against tracked vessels under COLREGs rules 13–17 (power-driven vessels
// in sight of one another). Anchors: MOOS-IvP's COLREGS avoidance behaviours (a latched
// encounter mode per contact, entered on CPA/TCPA criteria, left once the contact is past),
// Kuwata et al.'s velocity obstacles with COLREGs (the candidate headings are tested against
// each contact's relative velocity, restricted to the side the rule allows) and Woerner et al.
// 2018 (the entry criteria and the per-encounter figures the report gives).

#include <array>
#include <cstdint>

#include "gannet/math/signals.hpp"
#include "gannet/tasks/contact_tracker.hpp"
#include "gannet/tasks/guidance_signals.hpp"
#include "gannet/tasks/system_task.hpp"

namespace gannet::tasks {

/// The COLREGs situation of an encounter, from the own ship's side.
enum class Encounter : std::uint8_t { None, HeadOn, CrossingGiveWay, CrossingStandOn, Overtaking, Overtaken };
/// "head_on", "crossing_give_way", "crossing_stand_on", "overtaking", "overtaken" ("none").
std::string_view encounter_name(Encounter e) noexcept;

/// The rule's classification of a contact at relative position `d` (contact − own, NED) moving
/// at `vel_contact`, the own ship heading `own_heading_rad` at `own_speed_mps`:
///  * head-on (rule 14): the contact within head_on_sector of the bow and its course reciprocal
///    within head_on_sector;
///  * overtaking (rule 13): we come up from more than 22.5° abaft its beam, faster than it (a
///    contact slower than 0.3 m/s counts as one we overtake: keep clear of it);
///  * overtaken: it comes up from more than 22.5° abaft our beam, faster than us;
///  * crossing (rule 15): otherwise; give way to a vessel on our starboard side, stand on (rule
///    17) when it is on our port side.
Encounter classify_encounter(const math::Vec2& d, const math::Vec2& vel_contact, double own_heading_rad, double own_speed_mps,
                             double head_on_sector_rad) noexcept;

/// What happened in one encounter, for the report (Woerner et al.'s per-encounter figures).
struct EncounterRecord {
  std::uint32_t id = 0;
  Encounter situation = Encounter::None;
  bool active = false;  ///< the encounter is still open
  bool acted = false;   ///< the own ship altered course for it
  double first_action_rad = 0.0;  ///< signed heading change of the first action (+ starboard)
  double tcpa_at_action_s = 0.0;  ///< TCPA (as tracked) when the first action began
  double range_at_action_m = 0.0;
  math::Time action_time{};
  math::Time entry_time{};
};

/// System task "guidance.colregs": a filter between the running step's command and the
/// static-obstacle avoidance (guidance.avoid). set_nav(), set_contacts() (the tracker's
/// tracks), set_command(law's); update(); command() is what to execute.
///
/// A contact enters an encounter when its CPA (from the track, at the own ship's commanded
/// velocity) is under the required separation — clearance_m + hull_radius_m + half its length
/// (10 m when unknown), times separation_margin — with 0 ≤ TCPA ≤ horizon_s and range under
/// detection_range_m. Its situation is classified then (on the commanded heading: the course the
/// ship steers, not its bow mid-turn) and latched (MOOS-IvP) until it is past
/// (TCPA < 0 with the law's own command, range beyond the separation). Give-way situations
/// (head-on, crossing give-way, overtaking) act at once; stand-on (crossing stand-on, overtaken)
/// keep the law's course and speed until TCPA ≤ stand_on_act_tcpa_s with the CPA still short
/// (rule 17(a)(ii)/(b)), then act. An action is a heading ψ_ref + Δ, ψ_ref the law's heading when
/// the manoeuvre began: the smallest Δ in steps of 5° from min_action_rad up to max_action_rad
/// whose CPA with every acting contact is at least its separation; to starboard only for
/// head-on, crossing and stand-on (rules 14, 15, 17(c)), either side (the smaller) when
/// overtaking. Δ only grows during a manoeuvre, so the heading is readable and never dithers;
/// with no Δ clearing every contact, the one with the largest smallest CPA. Speed stays the law's.
/// noexcept and allocation-free; at most ContactTracker::kMaxContacts encounters.
class ColregsAvoidance final : public SystemTask {
 public:
  static constexpr std::size_t kMax = ContactTracker::kMaxContacts;

  std::string_view name() const noexcept override { return "guidance.colregs"; }
  const ParamSchema& schema() const noexcept override { return static_schema(); }
  static const ParamSchema& static_schema();

  void set_nav(const math::NavState& nav) noexcept { nav_ = nav; }
  /// The tracks (those with a state count); the pointer must stay valid until update().
  void set_contacts(const ContactTracker* tracker) noexcept { tracker_ = tracker; }
  void set_command(const GuidanceCommand& cmd) noexcept { in_ = cmd; }
  /// A vessel not to avoid (0: none): the one a dock or intercept step is closing on.
  void set_excluded(std::uint32_t id) noexcept { excluded_ = id; }
  [[nodiscard]] const GuidanceCommand& command() const noexcept { return out_; }
  /// True while the command was altered.
  [[nodiscard]] bool active() const noexcept { return maneuver_; }
  /// Every encounter so far (slots with id 0 unused).
  [[nodiscard]] const std::array<EncounterRecord, kMax>& encounters() const noexcept { return records_; }
  [[nodiscard]] double stand_on_act_tcpa_s() const noexcept { return stand_on_tcpa_s_; }

 private:
  void do_configure(const ParamSet& p) override;
  void do_start(math::Time now) noexcept override;
  void do_update(math::Time now, math::Duration dt) noexcept override;
  EncounterRecord* record_for(std::uint32_t id) noexcept;
  double separation(const ContactTrack& t) const noexcept;
  /// The encounters (latched situations, actions taken) and the manoeuvre (reference heading, Δ).
  std::uint32_t do_state_version() const noexcept override { return 1; }
  void do_snapshot(StateWriter& out) const override;
  RestoreResult do_restore(StateReader& in) noexcept override;

  double clearance_m_ = 15.0;
  double hull_radius_m_ = 1.9;
  double margin_ = 1.3;
  double horizon_s_ = 300.0;
  double detection_m_ = 2000.0;
  double head_on_sector_rad_ = 0.3490658503988659;  // 20°
  double stand_on_tcpa_s_ = 60.0;
  double min_action_rad_ = 0.3490658503988659;  // 20°, "readily apparent" (rule 8(b))
  double max_action_rad_ = 1.5707963267948966;

  const ContactTracker* tracker_ = nullptr;
  std::uint32_t excluded_ = 0;
  math::NavState nav_{};
  GuidanceCommand in_{};
  GuidanceCommand out_{};
  std::array<EncounterRecord, kMax> records_{};
  std::array<bool, kMax> acting_{};  ///< by record: the contact constrains the manoeuvre
  bool maneuver_ = false;
  double ref_heading_ = 0.0;
  double delta_ = 0.0;  ///< signed, + starboard
};

}  // namespace gannet::tasks
