#pragma once
// StageRegistry: the stages the lab admin configured (`pealab serve --stages FILE`), parsed and
// range-checked at start and on a reload (POST /api/admin/reload, SIGHUP), and their state while the server runs: link state, last contact,
// the run holding each (one run at a time per stage: a second one is refused, 409), and the
// e-stop latch, the server-level list of emergency stops. A client only ever names a stage;
// addresses, devices and limits come from the file alone.
#include <chrono>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "stages/stage_config.hpp"
#include "stages/stage_io.hpp"

namespace pealab::stages {

/// Parses the stages file's JSON {"stages": [...]} into configs. Throws json::ConfigError naming
/// the field's path (e.g. "stages[0].safety.u_max") and the allowed range; unknown fields (the
/// backend's field table says which are known), a duplicate name, safe_u outside [u_min, u_max],
/// a ramp faster than max_slew, or a window [x_min, x_max] that covers the ADC's whole
/// measurable range (it could never trip) are errors.
std::vector<StageConfig> parse_stages(const nlohmann::json& j);
/// Reads and parses a stages file (ConfigError also for an unreadable file or bad JSON).
std::vector<StageConfig> load_stages_file(const std::string& path);

/// The StageIo of a stage's backend (its descriptor's make_io), not opened yet.
std::unique_ptr<StageIo> make_stage_io(const StageConfig& cfg);

/// A second run asked for a stage that a run holds.
struct StageBusy {
  std::string stage;
  std::int64_t run_id;
};

/// A stage's latched emergency stop (POST /api/estop; released by POST /api/estop/reset).
struct EstopLatch {
  bool latched = false;
  std::string at, reason, source;  ///< ISO 8601 UTC; e.g. "emergency stop"; e.g. "POST /api/estop"
};

/// What a reload of the stages file changed, by stage name (file order).
struct StageDiff {
  std::vector<std::string> added, removed, changed, unchanged;
};

class StageRegistry {
 public:
  explicit StageRegistry(std::vector<StageConfig> stages);

  bool empty() const;
  /// The configured names, in file order.
  std::vector<std::string> names() const;
  /// The config of a stage, or nullptr. Configs are never freed (a run's session holds its
  /// stage's by reference): the pointer stays valid after a reload replaced or removed it.
  const StageConfig* find(const std::string& name) const;

  /// The diff replace() would apply (to_json(StageConfig) tells changed from unchanged).
  StageDiff diff(const std::vector<StageConfig>& next) const;
  /// A reload (StageRunner::reload checks no run holds a stage first): `next` becomes the
  /// configured set. An unchanged stage keeps its config and state; a changed one keeps its
  /// e-stop latch and last contact (its link is "idle" again); a removed one is forgotten here
  /// (a stored latch stays stored and holds again if it comes back).
  StageDiff replace(std::vector<StageConfig> next);

  /// Takes the stage for `run_id` (0 = being created, set_holder() follows); returns the
  /// refusal when another run holds it.
  std::optional<StageBusy> claim(const std::string& name, std::int64_t run_id);
  void set_holder(const std::string& name, std::int64_t run_id);
  /// Releases the stage if `run_id` holds it.
  void release(const std::string& name, std::int64_t run_id);
  /// The run holding a stage (0: none; -1: a run being created).
  std::int64_t holder(const std::string& name) const;

  /// Link state as the run's loop last saw it: "up" (measurements arrive), "lost", or "idle"
  /// (no run; the state of the last run stays in last_contact).
  void set_link(const std::string& name, const std::string& state, bool contact_now);

  /// The e-stop latch of a stage (state only: StageRunner stores and serialises it).
  void set_latch(const std::string& name, EstopLatch latch);
  EstopLatch latch(const std::string& name) const;
  /// Why a stage is held after its run ended (its controller hung and the far side has not yet
  /// confirmed safe_u), "" when it is not.
  void set_held(const std::string& name, std::string why);
  std::string held(const std::string& name) const;

  /// One emergency stop, kept in a small list (the last 20) served by GET /api/stages.
  void record_estop(nlohmann::json entry);

  /// GET /api/stages: {"stages": [{name, backend, <backend settings>, description, calibration,
  /// safety, link, last_contact, run_id, estop: {latched, at, reason, source}, held}],
  /// "estops": [...], "backends": [...]}. Addresses and device paths are shown (they are the
  /// admin's, not secrets); nothing else the file might hold is.
  nlohmann::json to_json() const;

 private:
  struct State {
    std::int64_t run_id = 0;
    std::string link = "idle";
    std::optional<std::chrono::system_clock::time_point> last_contact;
    EstopLatch latch;
    std::string held;
  };
  mutable std::mutex mutex_;
  std::deque<StageConfig> configs_;         // every config loaded, never freed (see find())
  std::vector<const StageConfig*> stages_;  // the configured set, in file order
  std::vector<State> state_;                // one per stages_ entry
  std::vector<nlohmann::json> estops_;
  std::size_t index(const std::string& name) const;  // npos when unknown; mutex_ held
  StageDiff diff_locked(const std::vector<StageConfig>& next) const;
};

/// A wall-clock time as GET /api/stages shows it: ISO 8601 UTC with milliseconds.
std::string iso_time(std::chrono::system_clock::time_point t);

/// Stage config <-> JSON as GET /api/stages shows it.
nlohmann::json to_json(const StageConfig& s);

}  // namespace pealab::stages
