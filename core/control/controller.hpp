#pragma once
// Controller interface (web/docs/design/architecture.md): reset() in setup, step() in the loop, internals() for
// traces, set_param() for live tuning. The loop that calls step() owns timing.
//
// Each controller type is described once by a ControllerDescriptor (type, label, schema,
// cross-field rule, signals, tuning space, presets, factory) registered from its own source file
// with a ControllerRegistrar; the JSON edge, the API, the CLI, tuning, the suite and the
// dashboard all read the registry (controller_registry()) instead of keeping lists.
#include <array>
#include <cmath>
#include <cstddef>
#include <deque>
#include <functional>
#include <iterator>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "common/param_schema.hpp"
#include "signal/reference.hpp"

namespace pealab {

/// What a sensor gives at one sample: time (s) and measured position (um).
struct Measurement {
  double t = 0.0;
  double x = 0.0;
};

/// Base of all controllers. Parameters are a fixed vector in schema order.
class Controller {
 public:
  virtual ~Controller() = default;

  /// Registry name, e.g. "open_loop".
  virtual std::string_view type() const noexcept = 0;
  /// Parameter schema (name, unit, default, range, help), in the order of `params()`.
  virtual ParamSchema schema() const noexcept = 0;
  /// Names of the internal signals exposed by `internals()` (recorded as trace channels).
  virtual std::span<const std::string_view> internal_names() const noexcept = 0;

  /// Setup: sample time dt (s) and the voltage the stage rests at before the first step.
  virtual void reset(double dt, double u_hold) = 0;
  /// Real-time: one control step; returns the commanded voltage (V, before the DAC).
  /// Must not allocate, lock, log or throw. A non-finite return means the controller diverged.
  virtual double step(const Measurement& y, const Setpoint& r) noexcept = 0;
  /// Real-time: current values of the internal signals (same order as internal_names()).
  virtual std::span<const double> internals() const noexcept = 0;
  /// Why the controller failed (a plugin threw), or nullptr. A failed controller's run ends as
  /// `failed` with this reason rather than `diverged`.
  virtual const char* fault() const noexcept { return nullptr; }

  /// Current parameter values (schema order).
  std::span<const double> params() const noexcept { return params_; }
  /// Live tuning: sets parameter `index` if in range; returns false (and changes nothing) otherwise.
  /// Real-time safe; derived quantities are refreshed by `on_params_changed()`. Cross-field rules
  /// (ControllerDescriptor::validate) are checked by the caller on the whole new vector first.
  bool set_param(std::size_t index, double value) noexcept {
    const auto s = schema();
    if (index >= s.size() || !param_in_range(s[index], value)) return false;
    params_[index] = value;
    on_params_changed();
    return true;
  }

 protected:
  explicit Controller(std::span<const double> values) : params_(values.begin(), values.end()) {}
  /// Recomputes cached quantities after a parameter change (must be real-time safe).
  virtual void on_params_changed() noexcept {}
  double p(std::size_t i) const noexcept { return params_[i]; }

 private:
  std::vector<double> params_;  // sized once at construction
};

/// One internal signal of a controller: trace channel name, unit, and the live chart it is drawn
/// in ("u" = control input, "adapt" = adaptation, "" = the "more channels" picker; see
/// chart_groups()). `right_axis` puts it on the chart's second y axis.
struct SignalSpec {
  std::string_view name;
  std::string_view unit;
  std::string_view group;
  std::string_view help;
  bool right_axis = false;
};

/// One searched parameter of `pealab tune`: schema name and search range; `log` = log-uniform.
struct TuneDim {
  std::string_view name;
  double lo, hi;
  bool log;
};

/// One named value of a preset.
struct PresetValue {
  std::string_view name;
  double value;
};
/// A named parameter set beyond the schema defaults ("paper" is always the defaults); values not
/// named keep their default.
struct PresetSpec {
  std::string_view name;
  std::string_view help;
  std::span<const PresetValue> values;
};

/// Cross-field rule over a full value vector (schema order), e.g. u_min < u_max. Returns the
/// parameter at fault and a message, or nullopt. Per-parameter ranges are checked before.
using ParamValidator = std::optional<ParamError> (*)(std::span<const double> values);

/// What every controller type describes of itself, apart from how it is built.
struct ControllerText {
  std::string_view type;         ///< registry name: lower case letters, digits, '_'
  std::string_view label;        ///< human name, e.g. "PID+DOB"
  std::string_view description;  ///< one line, cites the paper's equations
  ParamSchema schema;
  std::span<const SignalSpec> signals;  ///< internals(), in order
  std::span<const TuneDim> tuning;      ///< `pealab tune` search space (empty: not tunable)
  std::span<const PresetSpec> presets;  ///< beyond "paper" (the defaults)
  ParamValidator validate = nullptr;    ///< cross-field rule (nullptr: none)
  int order = 100;                      ///< listing order (Table 2's columns first)
};

/// The registry entry of one controller type.
struct ControllerDescriptor : ControllerText {
  /// Builds an instance from a checked value vector (use create_controller(), which checks).
  std::function<std::unique_ptr<Controller>(std::span<const double>)> create;
  std::string plugin_file;    ///< shared library it came from ("" = built in)
  std::string plugin_sha256;  ///< hex SHA-256 of that file
};
using ControllerInfo = ControllerDescriptor;  ///< the older name

/// A snapshot of the registered controller types, in `order` (open_loop first): a range of
/// `const ControllerDescriptor&`. Plugins may be registered while the server runs (a reload):
/// a snapshot never changes, and every entry it points to lives as long as the process.
class ControllerList {
 public:
  using Entries = std::vector<const ControllerDescriptor*>;
  class iterator {
   public:
    using iterator_category = std::forward_iterator_tag;
    using value_type = ControllerDescriptor;
    using difference_type = std::ptrdiff_t;
    using pointer = const ControllerDescriptor*;
    using reference = const ControllerDescriptor&;
    iterator() = default;
    explicit iterator(Entries::const_iterator it) : it_(it) {}
    reference operator*() const { return **it_; }
    pointer operator->() const { return *it_; }
    iterator& operator++() { ++it_; return *this; }
    iterator operator++(int) { auto old = *this; ++it_; return old; }
    bool operator==(const iterator& o) const { return it_ == o.it_; }

   private:
    Entries::const_iterator it_;
  };
  explicit ControllerList(std::shared_ptr<const Entries> e) : e_(std::move(e)) {}
  iterator begin() const { return iterator(e_->begin()); }
  iterator end() const { return iterator(e_->end()); }
  std::size_t size() const noexcept { return e_->size(); }
  bool empty() const noexcept { return e_->empty(); }
  const ControllerDescriptor& operator[](std::size_t i) const { return *(*e_)[i]; }

 private:
  std::shared_ptr<const Entries> e_;
};

/// All registered controller types, in `order`. Registration happens at static initialisation
/// (built-ins), at start-up and on a reload (plugins); reading is safe from any thread meanwhile.
ControllerList controller_registry();
/// The registry entry for `type`, or nullptr. Entries are never removed or moved: the pointer
/// stays valid for the life of the process.
const ControllerDescriptor* find_controller(std::string_view type) noexcept;
/// Schema defaults of `info` (the paper's Table 1 values for the paper's controllers).
std::vector<double> default_params(const ControllerText& info);

/// Problems of a descriptor (empty type, bad names, defaults out of range, a tuning dimension or
/// preset naming no parameter, defaults failing validate()...), or nullopt when it is sound.
std::optional<std::string> check_descriptor(const ControllerText& d);
/// Adds a descriptor; throws std::invalid_argument naming the problem (check_descriptor, a
/// duplicate type). Returns the stored entry.
const ControllerDescriptor& register_controller(ControllerDescriptor d);
/// Problems met by ControllerRegistrar at static initialisation (a test asserts none).
const std::vector<std::string>& registration_errors() noexcept;

/// The one parameter check: ranges (check_ranges) then the type's cross-field rule. Used by the
/// JSON edge, live tuning (current values with the change applied), the CLI and create_controller.
std::optional<ParamError> check_controller_params(const ControllerText& d, std::span<const double> values);
/// Checks `values` (empty = defaults) and builds the controller; throws std::invalid_argument
/// "controller.params.<field>: message" when the check fails.
std::unique_ptr<Controller> create_controller(const ControllerDescriptor& d, std::span<const double> values);

/// Registers a built-in from its own source file: `const ControllerRegistrar kReg{{...}};`.
struct ControllerRegistrar {
  explicit ControllerRegistrar(ControllerDescriptor d) noexcept;
};

/// The factory of a built-in whose constructor takes the value span.
template <class C>
std::unique_ptr<Controller> make_controller_of(std::span<const double> params) {
  return std::make_unique<C>(params);
}

/// The fixed trace channels every run records (before the controller's signals), with units and
/// live chart groups.
std::span<const SignalSpec> fixed_channels() noexcept;

/// A live chart: key (SignalSpec::group), title, subtitle and y-axis label.
struct ChartGroup {
  std::string_view key;
  std::string_view title;
  std::string_view subtitle;
  std::string_view unit;
};
/// The live view's charts, in display order.
std::span<const ChartGroup> chart_groups() noexcept;

/// The u_min < u_max rule shared by controllers with an actuator range (indices into the schema).
std::optional<ParamError> check_u_range(std::span<const double> v, std::size_t u_min, std::size_t u_max);

}  // namespace pealab
