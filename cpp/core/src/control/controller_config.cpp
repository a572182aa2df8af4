// What is derived from visitFields (controller_config.hpp): validation and the text setter.
#include "hwall/control/controller_config.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <type_traits>

namespace hwall::control {

bool FieldRange::contains(double value) const {
  if (!std::isfinite(value)) return false;
  const bool above = min_open ? value > min : value >= min;
  const bool below = max_open ? value < max : value <= max;
  return above && below;
}

std::string FieldRange::text() const {
  std::ostringstream out;
  const bool has_min = std::isfinite(min), has_max = std::isfinite(max);
  if (has_min && has_max) {
    out << "in " << (min_open ? "(" : "[") << min << ", " << max << (max_open ? ")" : "]");
  } else if (has_min) {
    out << (min_open ? "> " : ">= ") << min;
  } else if (has_max) {
    out << (max_open ? "< " : "<= ") << max;
  } else {
    out << "finite";
  }
  return out.str();
}

const char* toString(BoardPath path) noexcept {
  return path == BoardPath::kCylindrical ? "cylindrical" : "cartesian";
}

BoardPath boardPathFromString(std::string_view text) {
  if (text == "cylindrical") return BoardPath::kCylindrical;
  if (text == "cartesian") return BoardPath::kCartesian;
  throw std::invalid_argument("motion.path must be \"cylindrical\" or \"cartesian\" (got \"" + std::string(text) + "\")");
}

namespace {

// Each field against its own range.
struct RangeCheck {
  std::ostringstream& out;
  int num_joints;

  void operator()(const FieldSpec& f, double value) const {
    if (!f.range.contains(value))
      out << f.name << " must be finite and " << f.range.text() << " (got " << value << ")\n";
  }
  void operator()(const FieldSpec& f, int value) const {
    if (!f.range.contains(value)) out << f.name << " must be " << f.range.text() << " (got " << value << ")\n";
  }
  void operator()(const FieldSpec& f, const Eigen::VectorXd& value) const {
    if (value.size() != 0 && value.size() != num_joints)
      out << f.name << " must be empty or have " << num_joints << " values (got " << value.size() << ")\n";
    for (Eigen::Index i = 0; i < value.size(); ++i) {
      if (!f.range.contains(value[i])) {
        out << f.name << " must be " << f.range.text() << " in every element (element " << i << " is " << value[i]
            << ")\n";
        break;
      }
    }
  }
  void operator()(const FieldSpec& f, const Eigen::Vector3d& value) const {
    for (Eigen::Index i = 0; i < 3; ++i) {
      if (!f.range.contains(value[i])) {
        out << f.name << " must be " << f.range.text() << " in every element (got [" << value.transpose()
            << "])\n";
        break;
      }
    }
  }
  void operator()(const FieldSpec&, BoardPath) const {}  // an enum: any value of it is valid
};

// The relations between fields (each also a bound of one field's own range, named first).
void checkRelations(std::ostringstream& out, const ControllerConfig& c) {
  if (!(c.joint_speed_brake_fraction >= c.reference_joint_speed_fraction &&
        c.joint_speed_brake_fraction < c.velocity_limit_fraction))
    out << "joint_speed_brake_fraction must be in [reference_joint_speed_fraction, velocity_limit_fraction): the brake "
           "must not fight the path and must act before the safe stop (got "
        << c.joint_speed_brake_fraction << ")\n";
  if (!(c.reference_joint_speed_fraction < c.velocity_limit_fraction))
    out << "reference_joint_speed_fraction must be in (0, velocity_limit_fraction) (got "
        << c.reference_joint_speed_fraction << "): the reference must leave headroom below the safe stop\n";
  if (!(c.contact_threshold_moving_N >= c.contact_threshold_N))
    out << "contact_threshold_moving_N must be >= contact_threshold_N (got " << c.contact_threshold_moving_N << ")\n";
  if (c.release_threshold_N >= c.contact_threshold_N)
    out << "release_threshold_N must be below contact_threshold_N (hysteresis; got " << c.release_threshold_N
        << " >= " << c.contact_threshold_N << ")\n";
  if (c.force_limit_N <= c.contact_threshold_N) out << "force_limit_N must be above contact_threshold_N\n";
  if (!(c.door_contact_threshold_N > c.release_threshold_N))
    out << "door_contact_threshold_N must be above release_threshold_N (got " << c.door_contact_threshold_N << ")\n";
  const auto hysteresis = [&](const char* enter, double enter_value, const char* leave, double leave_value) {
    if (!(leave_value >= enter_value))
      out << leave << " must be >= " << enter << " (hysteresis; got " << leave_value << " < " << enter_value << ")\n";
  };
  hysteresis("arrived_position_m", c.arrived_position_m, "arrived_position_leave_m", c.arrived_position_leave_m);
  hysteresis("arrived_angle_rad", c.arrived_angle_rad, "arrived_angle_leave_rad", c.arrived_angle_leave_rad);
  hysteresis("arrived_speed_mps", c.arrived_speed_mps, "arrived_speed_leave_mps", c.arrived_speed_leave_mps);
  if (c.observer.gain_per_s * c.tick_s >= 1.0)
    out << "observer.gain_per_s times tick_s must be < 1 (got " << c.observer.gain_per_s << " per s at a " << c.tick_s
        << " s tick): the discrete observer is unstable beyond\n";
  // Tick timing (issue 11).
  if (!(c.tick_s <= c.late_period_s && c.late_period_s <= c.max_period_s))
    out << "late_period_s must be in [tick_s, max_period_s] (got " << c.late_period_s << " s for a " << c.tick_s
        << " s tick and max_period_s " << c.max_period_s << ")\n";
  if (c.observer.gain_per_s * c.max_period_s >= 1.0)
    out << "max_period_s times observer.gain_per_s must be < 1 (got " << c.max_period_s << " s at "
        << c.observer.gain_per_s << " per s): the observer's longest step must stay monotone\n";
  if (c.link_velocity_observer_rad_s * c.max_period_s >= 0.5)
    out << "max_period_s times link_velocity_observer_rad_s must be < 0.5 (got " << c.max_period_s << " s at "
        << c.link_velocity_observer_rad_s << " rad/s): the link observer's longest step must stay well damped\n";
  if (c.observer.onset_gain_per_s * c.max_period_s >= 1.0)
    out << "max_period_s times observer.onset_gain_per_s must be < 1 (got " << c.max_period_s << " s at "
        << c.observer.onset_gain_per_s << " per s): the onset channel's longest step must stay monotone\n";
  if (!(c.contact_onset_confirm_N > c.release_threshold_N && c.contact_onset_confirm_N <= c.contact_threshold_N))
    out << "contact_onset_confirm_N must be in (release_threshold_N, contact_threshold_N] (got " << c.contact_onset_confirm_N
        << " for " << c.release_threshold_N << " and " << c.contact_threshold_N << ")\n";
  if (!(c.max_state_gap_s >= 2.0 * c.tick_s))
    out << "max_state_gap_s must be >= 2 tick_s (got " << c.max_state_gap_s << " s at a " << c.tick_s
        << " s tick): a state one lost message late must still count as on time\n";
  if (!(c.door_max_stiffness_N_per_m * 19.0 <= c.hold_stiffness_N_per_m))
    out << "door_max_stiffness_N_per_m must be <= hold_stiffness_N_per_m / 19 (got " << c.door_max_stiffness_N_per_m
        << " under " << c.hold_stiffness_N_per_m << " N/m): the board renders a door in series with its hold "
        << "stiffness, and a stiffer door would feel more than 5 % soft\n";
  if (!(c.path_lead_stop_m > c.path_lead_slow_m))
    out << "path_lead_stop_m must be above path_lead_slow_m (got " << c.path_lead_stop_m << " <= " << c.path_lead_slow_m
        << ")\n";
  if (!(c.collision_threshold_N > c.contact_threshold_N && c.collision_threshold_moving_N > c.contact_threshold_moving_N))
    out << "collision_threshold_N and collision_threshold_moving_N must be above contact_threshold_N and "
        << "contact_threshold_moving_N (got " << c.collision_threshold_N << " / " << c.collision_threshold_moving_N
        << " for " << c.contact_threshold_N << " / " << c.contact_threshold_moving_N
        << "): a push on the board's face must be a contact before it is a collision\n";
  if (!(c.collision_release_N < c.collision_threshold_N && c.collision_yield_N >= c.collision_threshold_N))
    out << "collision_release_N must be below collision_threshold_N and collision_yield_N at least it (got "
        << c.collision_release_N << ", " << c.collision_threshold_N << ", " << c.collision_yield_N << ")\n";
  if (!(c.integral_limit_N < c.force_limit_N))
    out << "integral_limit_N must be below force_limit_N (got " << c.integral_limit_N << " >= " << c.force_limit_N
        << "): the co-location integral alone must not push past the hand limit\n";
  if (std::abs(c.observer.sample_frequency_Hz * c.tick_s - 1.0) > 1e-6)
    out << "observer.sample_frequency_Hz must be 1 / tick_s (got " << c.observer.sample_frequency_Hz << " Hz for a "
        << c.tick_s << " s tick)\n";
}

[[noreturn]] void unknownField(std::string_view name) {
  std::string known;
  visitFields(ControllerConfig{}, [&](const FieldSpec& f, const auto&) {
    known += (known.empty() ? "" : ", ") + std::string(f.name);
  });
  throw std::invalid_argument("unknown ControllerConfig field '" + std::string(name) + "' (known: " + known + ")");
}

double parseNumber(std::string_view name, std::string_view text) {
  const std::string s(text);
  char* end = nullptr;
  errno = 0;
  const double value = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || errno == ERANGE)
    throw std::invalid_argument(std::string(name) + " wants a number (got \"" + s + "\")");
  return value;
}

Eigen::VectorXd parseList(std::string_view name, std::string_view text) {
  std::vector<double> values;
  std::size_t begin = 0;
  while (begin <= text.size() && !text.empty()) {
    const std::size_t comma = text.find(',', begin);
    const std::size_t end = comma == std::string_view::npos ? text.size() : comma;
    values.push_back(parseNumber(name, text.substr(begin, end - begin)));
    if (comma == std::string_view::npos) break;
    begin = comma + 1;
  }
  return Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
}

// Sets the named field from text.
struct TextSetter {
  std::string_view name;
  std::string_view text;
  bool found = false;

  void operator()(const FieldSpec& f, double& value) { if (matches(f)) value = parseNumber(name, text); }
  void operator()(const FieldSpec& f, int& value) {
    if (!matches(f)) return;
    const double number = parseNumber(name, text);
    if (number != std::floor(number) || std::abs(number) > 1e9)
      throw std::invalid_argument(std::string(name) + " wants a whole number (got \"" + std::string(text) + "\")");
    value = static_cast<int>(number);
  }
  void operator()(const FieldSpec& f, Eigen::VectorXd& value) { if (matches(f)) value = parseList(name, text); }
  void operator()(const FieldSpec& f, Eigen::Vector3d& value) {
    if (!matches(f)) return;
    const Eigen::VectorXd v = parseList(name, text);
    if (v.size() != 3)
      throw std::invalid_argument(std::string(name) + " wants 3 comma-separated numbers (got \"" + std::string(text) + "\")");
    value = v;
  }
  void operator()(const FieldSpec& f, BoardPath& value) { if (matches(f)) value = boardPathFromString(text); }

  bool matches(const FieldSpec& f) {
    if (name != f.name) return false;
    found = true;
    return true;
  }
};

}  // namespace

std::string validateControllerConfig(const ControllerConfig& c, int num_joints) {
  std::ostringstream out;
  visitFields(c, RangeCheck{out, num_joints});
  checkRelations(out, c);
  return out.str();
}

void setControllerConfigField(ControllerConfig& config, std::string_view name, std::string_view value) {
  TextSetter setter{name, value};
  visitFields(config, setter);
  if (!setter.found) unknownField(name);
}

double* controllerConfigNumber(ControllerConfig& config, std::string_view name) {
  double* number = nullptr;
  bool found = false;
  visitFields(config, [&](const FieldSpec& f, auto& value) {
    if (name != f.name) return;
    found = true;
    if constexpr (std::is_same_v<std::decay_t<decltype(value)>, double>) number = &value;
  });
  if (!found) unknownField(name);
  if (number == nullptr)
    throw std::invalid_argument("ControllerConfig field '" + std::string(name) +
                                "' is not a single number (a whole number, a list or a word): set it with "
                                "setControllerConfigField");
  return number;
}

std::string controllerConfigFieldText(const ControllerConfig& config, std::string_view name) {
  std::ostringstream out;
  out.precision(17);
  bool found = false;
  visitFields(config, [&](const FieldSpec& f, const auto& value) {
    if (name != f.name) return;
    found = true;
    using T = std::decay_t<decltype(value)>;
    if constexpr (std::is_same_v<T, BoardPath>) {
      out << toString(value);
    } else if constexpr (std::is_same_v<T, double> || std::is_same_v<T, int>) {
      out << value;
    } else {
      for (Eigen::Index i = 0; i < value.size(); ++i) out << (i ? "," : "") << value[i];
    }
  });
  if (!found) unknownField(name);
  return out.str();
}

const std::vector<std::string>& controllerNodeOwnKeys() {
  static const std::vector<std::string> keys{"urdf_path", "map_path", "status_rate_hz"};
  return keys;
}

}  // namespace hwall::control
