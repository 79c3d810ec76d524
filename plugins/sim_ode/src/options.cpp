// Strict parsing of the sim_ode options: every key is known, every value checked. The YAML is read
// by the shared strict reader (telemand/config/yaml_reader.hpp).
#include "options.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <initializer_list>
#include <sstream>
#include <vector>

#include "telemand/config/yaml_reader.hpp"

namespace telemand::sim_ode {
namespace {

std::string describe(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "nothing";
  if (node.IsScalar()) return node.Scalar().empty() ? "an empty value" : node.Scalar();
  if (node.IsSequence()) return "a sequence of " + std::to_string(node.size());
  return "a map";
}

// Where the options are: "sim_ode options" with key paths from the options' top (options given
// as text of their own), or the configuration file with key paths from its top
// ("backend.options.contact.mu").
struct Source {
  std::string name = "sim_ode options";
  std::string prefix;  // key path of the options node ("" for options of their own)
  std::string key(const std::string& path) const { return prefix.empty() ? path : prefix + "." + path; }
  std::string where(const YAML::Mark& mark) const {
    std::string s = name;
    if (mark.line >= 0) s += ":" + std::to_string(mark.line + 1) + ":" + std::to_string(mark.column + 1);
    return s;
  }
};

std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

// A map of the options with its dotted path; reading a key records it, finish() rejects the rest.
class Section {
 public:
  Section(const Source& src, YAML::Node node, std::string path)
      : src_(src), node_(std::move(node)), path_(std::move(path)) {}

  std::string key_path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  [[noreturn]] void fail(const std::string& key, const std::string& expected) const {
    const YAML::Node n = at(key);
    throw OptionError(src_.where(n.IsDefined() ? n.Mark() : node_.Mark()) + ": " + key_path(key) + ": expected " +
                      expected + ", found " + describe(n));
  }

  bool has(const std::string& key) {
    known_.push_back(key);
    return node_.IsMap() && at(key).IsDefined() && !at(key).IsNull();
  }

  void number(const std::string& key, double& value, double min, double max) {
    if (!has(key)) return;
    const YAML::Node n = at(key);
    double v = 0.0;
    if (!n.IsScalar() || !YAML::convert<double>::decode(n, v) || !std::isfinite(v) || v < min || v > max) {
      fail(key, "a number in [" + num(min) + ", " + num(max) + "]");
    }
    value = v;
  }
  void optional_number(const std::string& key, std::optional<double>& value, double min, double max) {
    double v = value.value_or(0.0);
    if (!has(key)) return;
    number(key, v, min, max);
    value = v;
  }
  void integer(const std::string& key, int& value, int min, int max) {
    if (!has(key)) return;
    const YAML::Node n = at(key);
    int v = 0;
    if (!n.IsScalar() || !YAML::convert<int>::decode(n, v) || v < min || v > max) {
      fail(key, "an integer in [" + std::to_string(min) + ", " + std::to_string(max) + "]");
    }
    value = v;
  }
  void boolean(const std::string& key, bool& value) {
    if (!has(key)) return;
    const YAML::Node n = at(key);
    bool v = false;
    if (!n.IsScalar() || !YAML::convert<bool>::decode(n, v)) fail(key, "true or false");
    value = v;
  }
  void choice(const std::string& key, std::string& value, std::initializer_list<const char*> choices) {
    if (!has(key)) return;
    const YAML::Node n = at(key);
    std::string list;
    for (const char* c : choices) {
      list += std::string(list.empty() ? "" : " | ") + c;
      if (n.IsScalar() && n.Scalar() == c) {
        value = c;
        return;
      }
    }
    fail(key, "one of " + list);
  }
  template <std::size_t N>
  void numbers(const std::string& key, std::array<double, N>& value, double min, double max) {
    double* out = value.data();
    numbers_into(key, out, N, min, max);
  }
  template <int N>
  void vector(const std::string& key, Eigen::Matrix<double, N, 1>& value, double min, double max) {
    numbers_into(key, value.data(), N, min, max);
  }
  template <int N>
  void optional_vector(const std::string& key, std::optional<Eigen::Matrix<double, N, 1>>& value, double min,
                       double max) {
    Eigen::Matrix<double, N, 1> v = Eigen::Matrix<double, N, 1>::Zero();
    if (!has(key)) return;
    vector(key, v, min, max);
    value = v;
  }

  void text(const std::string& key, std::string& value) {
    if (!has(key)) return;
    const YAML::Node n = at(key);
    if (!n.IsScalar() || n.Scalar().empty()) fail(key, "a non-empty string");
    value = n.Scalar();
  }

  /// The sequence under `key` (empty when absent); marks the key known.
  YAML::Node raw_sequence(const std::string& key) {
    known_.push_back(key);
    const YAML::Node n = node_.IsMap() ? at(key) : YAML::Node();
    if (!n.IsDefined() || n.IsNull()) return YAML::Node(YAML::NodeType::Sequence);
    if (!n.IsSequence()) fail(key, "a sequence");
    return n;
  }

  Section section(const std::string& key) {
    known_.push_back(key);
    const YAML::Node n = node_.IsMap() ? at(key) : YAML::Node();
    if (n.IsDefined() && !n.IsNull() && !n.IsMap()) fail(key, "a map");
    return Section(src_, n.IsDefined() && !n.IsNull() ? n : YAML::Node(YAML::NodeType::Map), key_path(key));
  }
  /// The raw map (for free-form keys such as arm names); marks the key known.
  YAML::Node raw_map(const std::string& key) {
    known_.push_back(key);
    const YAML::Node n = node_.IsMap() ? at(key) : YAML::Node();
    if (!n.IsDefined() || n.IsNull()) return YAML::Node(YAML::NodeType::Map);
    if (!n.IsMap()) fail(key, "a map");
    return n;
  }

  void finish() const {
    if (!node_.IsMap()) return;
    for (auto it = node_.begin(); it != node_.end(); ++it) {
      const std::string key = it->first.Scalar();
      bool ok = false;
      for (const auto& k : known_) ok = ok || k == key;
      if (!ok) {
        std::string list;
        for (const auto& k : known_) list += (list.empty() ? "" : ", ") + k;
        throw OptionError(src_.where(it->first.Mark()) + ": " + key_path(key) +
                          ": unknown key; expected one of: " + list);
      }
    }
  }

 private:
  void numbers_into(const std::string& key, double* out, std::size_t n_values, double min, double max) {
    if (!has(key)) return;
    const YAML::Node n = at(key);
    const std::string expected =
        "a sequence of " + std::to_string(n_values) + " numbers in [" + num(min) + ", " + num(max) + "]";
    if (!n.IsSequence() || n.size() != n_values) fail(key, expected);
    for (std::size_t i = 0; i < n_values; ++i) {
      double v = 0.0;
      if (!n[i].IsScalar() || !YAML::convert<double>::decode(n[i], v) || !std::isfinite(v) || v < min || v > max) {
        throw OptionError(src_.where(n[i].Mark()) + ": " + key_path(key) + "[" + std::to_string(i) + "]: expected " +
                          "a number in [" + num(min) + ", " + num(max) + "], found " + describe(n[i]));
      }
      out[i] = v;
    }
  }

  // Const access: yaml-cpp's non-const operator[] may insert the key.
  YAML::Node at(const std::string& key) const {
    const YAML::Node& n = node_;
    return n[key];
  }

  const Source& src_;
  YAML::Node node_;
  std::string path_;
  std::vector<std::string> known_;
};

void read_side(Section& s, SideWorldOptions& o) {
  s.vector("root_xyz_m", o.root_xyz_m, -100.0, 100.0);
  s.vector("root_rpy_rad", o.root_rpy_rad, -7.0, 7.0);
}

void read_object(Section s, ObjectOptions& o, const char* size_key, double size_max) {
  s.boolean("enabled", o.enabled);
  s.optional_vector("xy_m", o.xy_m, -10.0, 10.0);
  s.number("yaw_rad", o.yaw_rad, -7.0, 7.0);
  s.number("mass_kg", o.mass_kg, 1e-3, 100.0);
  s.vector(size_key, o.size_m, 1e-3, size_max);
  s.finish();
}

// The options under `root` (a null node: all defaults).
SimOptions parse_root(const YAML::Node& root, const Source& src) {
  SimOptions o;
  o.avatar_world.vase.mass_kg = 0.4;
  o.avatar_world.vase.size_m = Eigen::Vector3d(0.045, 0.20, 0.0);
  o.avatar_world.bar.mass_kg = 0.3;
  o.avatar_world.bar.size_m = Eigen::Vector3d(0.03, 0.25, 0.03);
  o.avatar_world.hole_part.mass_kg = 0.5;
  o.avatar_world.hole_part.size_m = Eigen::Vector3d(0.12, 0.04, 0.04);

  if (!root.IsDefined() || root.IsNull()) return o;
  if (!root.IsMap()) {
    throw OptionError(src.where(root.Mark()) + ": " + (src.prefix.empty() ? "" : src.prefix + ": ") +
                      "expected a map of options, found " + describe(root));
  }
  Section top(src, root, src.prefix);

  {
    Section s = top.section("world");
    s.number("step_s", o.world.step_s, 1e-5, 0.01);
    s.number("erp", o.world.erp, 0.0, 1.0);
    s.number("cfm", o.world.cfm, 0.0, 1.0);
    s.integer("max_substeps", o.world.max_substeps, 1, 1000);
    s.finish();
  }
  {
    Section s = top.section("contact");
    s.number("stiffness_N_m", o.contact.stiffness_N_m, 1.0, 1e9);
    s.number("damping_Ns_m", o.contact.damping_Ns_m, 0.0, 1e7);
    s.number("mu", o.contact.mu, 0.0, 10.0);
    s.integer("max_per_pair", o.contact.max_per_pair, 1, 32);
    s.integer("max_contacts", o.contact.max_contacts, 1, 100000);
    s.finish();
  }
  {
    Section s = top.section("arm");
    s.choice("friction", o.arm.friction, {"auto", "gaz", "viscous", "none"});
    s.number("friction_scale", o.arm.friction_scale, 0.0, 10.0);
    s.number("viscous_Nms_rad", o.arm.viscous_Nms_rad, 0.0, 100.0);
    s.number("tau_measured_noise_Nm", o.arm.tau_measured_noise_Nm, 0.0, 10.0);
    s.number("tau_ext_noise_Nm", o.arm.tau_ext_noise_Nm, 0.0, 10.0);
    s.number("F_ext_damping", o.arm.F_ext_damping, 0.0, 10.0);
    s.number("default_tool_mass_kg", o.arm.default_tool_mass_kg, 1e-3, 100.0);
    s.number("default_tool_radius_m", o.arm.default_tool_radius_m, 1e-3, 1.0);
    s.boolean("static_collision", o.arm.static_collision);
    s.boolean("arm_arm_collision", o.arm.arm_arm_collision);
    s.finish();
  }
  {
    Section s = top.section("ft_sensor");
    s.number("rate_hz", o.ft.rate_hz, 1.0, 10000.0);
    s.number("lowpass_hz", o.ft.lowpass_hz, 0.0, 5000.0);
    s.numbers("noise_std", o.ft.noise_std, 0.0, 100.0);
    s.number("noise_scale", o.ft.noise_scale, 0.0, 100.0);
    s.boolean("bias", o.ft.bias);
    s.numbers("bias_nominal", o.ft.bias_nominal, -1000.0, 1000.0);
    s.numbers("bias_offset_std", o.ft.bias_offset_std, 0.0, 1000.0);
    s.numbers("bias_drift_std", o.ft.bias_drift_std, 0.0, 100.0);
    s.numbers("resolution", o.ft.resolution, 0.0, 10.0);
    s.finish();
    if (o.ft.lowpass_hz >= 0.5 * o.ft.rate_hz) {
      throw OptionError(src.where(root.Mark()) + ": " + src.key("ft_sensor.lowpass_hz") +
                        ": expected a number below half of " + src.key("ft_sensor.rate_hz") + " (" +
                        num(0.5 * o.ft.rate_hz) + "), found " + num(o.ft.lowpass_hz));
    }
  }
  {
    Section s = top.section("operator_world");
    read_side(s, o.operator_world);
    s.finish();
  }
  {
    Section s = top.section("avatar_world");
    read_side(s, o.avatar_world);
    {
      Section t = s.section("table");
      TableOptions& to = o.avatar_world.table;
      t.boolean("enabled", to.enabled);
      t.optional_number("top_z_m", to.top_z_m, -10.0, 10.0);
      t.number("clearance_m", to.clearance_m, 0.0, 2.0);
      t.optional_vector("center_xy_m", to.center_xy_m, -10.0, 10.0);
      t.vector("size_xy_m", to.size_xy_m, 0.01, 20.0);
      t.finish();
    }
    read_object(s.section("vase"), o.avatar_world.vase, "size_m", 2.0);
    read_object(s.section("bar"), o.avatar_world.bar, "size_m", 2.0);
    read_object(s.section("hole_part"), o.avatar_world.hole_part, "size_m", 2.0);
    const YAML::Node obstacles = s.raw_sequence("obstacles");
    for (std::size_t i = 0; i < obstacles.size(); ++i) {
      const std::string path = src.key("avatar_world.obstacles[" + std::to_string(i) + "]");
      if (!obstacles[i].IsMap()) {
        throw OptionError(src.where(obstacles[i].Mark()) + ": " + path +
                          ": expected a map {name, size_m, xyz_m, rpy_rad, mu}, found " + describe(obstacles[i]));
      }
      Section b(src, obstacles[i], path);
      ObstacleOptions ob;
      ob.name = "obstacle " + std::to_string(i);
      b.text("name", ob.name);
      if (!b.has("size_m")) b.fail("size_m", "a sequence of 3 numbers (box edge lengths, m)");
      b.vector("size_m", ob.size_m, 1e-3, 20.0);
      if (!b.has("xyz_m")) b.fail("xyz_m", "a sequence of 3 numbers (box centre, common frame, m)");
      b.vector("xyz_m", ob.xyz_m, -20.0, 20.0);
      b.vector("rpy_rad", ob.rpy_rad, -7.0, 7.0);
      b.optional_number("mu", ob.mu, 0.0, 10.0);
      b.finish();
      o.avatar_world.obstacles.push_back(ob);
    }
    {
      Section h = s.section("held_object");
      HeldObjectOptions& ho = o.avatar_world.held_object;
      h.boolean("enabled", ho.enabled);
      h.choice("shape", ho.shape, {"cylinder", "box"});
      h.vector("size_m", ho.size_m, 0.0, 2.0);
      h.number("mass_kg", ho.mass_kg, 1e-3, 100.0);
      h.text("arm", ho.arm);
      h.optional_vector("offset_xyz_m", ho.offset_xyz_m, -2.0, 2.0);
      h.vector("offset_rpy_rad", ho.offset_rpy_rad, -7.0, 7.0);
      h.finish();
      const bool cylinder = ho.shape == "cylinder";
      const Eigen::Vector3d& sz = ho.size_m;
      if (sz.x() < 1e-3 || sz.y() < 1e-3 || (!cylinder && sz.z() < 1e-3)) {
        throw OptionError(src.where(root.Mark()) + ": " + src.key("avatar_world.held_object.size_m") + ": expected " +
                          (cylinder ? std::string("[radius, height, -] with radius and height >= 0.001 m")
                                    : std::string("[x, y, z] box edges >= 0.001 m")) +
                          ", found [" + num(sz.x()) + ", " + num(sz.y()) + ", " + num(sz.z()) + "]");
      }
    }
    s.finish();
    const Eigen::Vector3d& hp = o.avatar_world.hole_part.size_m;
    if (hp.y() >= hp.x()) {
      throw OptionError(src.where(root.Mark()) + ": " + src.key("avatar_world.hole_part.size_m") +
                        ": expected [outer side, hole side, height] with hole side < outer side, found hole " +
                        num(hp.y()) + " >= outer " + num(hp.x()));
    }
  }
  {
    Section s = top.section("virtual_human");
    s.number("K_t_N_m", o.human.K_t_N_m, 0.0, 1e5);
    s.number("D_t_Ns_m", o.human.D_t_Ns_m, 0.0, 1e4);
    s.number("K_r_Nm_rad", o.human.K_r_Nm_rad, 0.0, 1e4);
    s.number("D_r_Nms_rad", o.human.D_r_Nms_rad, 0.0, 1e3);
    s.number("force_limit_N", o.human.force_limit_N, 0.0, 1e4);
    s.number("torque_limit_Nm", o.human.torque_limit_Nm, 0.0, 1e3);
    const YAML::Node hands = s.raw_map("hands");
    for (auto it = hands.begin(); it != hands.end(); ++it) {
      const std::string v = it->second.IsScalar() ? it->second.Scalar() : "";
      if (v != "left" && v != "right") {
        throw OptionError(src.where(it->second.Mark()) + ": " + src.key("virtual_human.hands." + it->first.Scalar()) +
                          ": expected left or right, found " + describe(it->second));
      }
      o.human.hand_of[it->first.Scalar()] = v;
    }
    s.finish();
  }
  {
    Section s = top.section("glove");
    s.number("rate_hz", o.glove.rate_hz, 1.0, 10000.0);
    s.number("brake_engage_level", o.glove.brake_engage_level, 1e-6, 1.0);
    s.finish();
  }
  {
    Section s = top.section("hands");
    s.boolean("enabled", o.hands.enabled);
    s.number("rate_hz", o.hands.rate_hz, 1.0, 10000.0);
    s.number("finger_mu", o.hands.finger_mu, 0.0, 10.0);
    s.number("current_noise_mA", o.hands.current_noise_mA, 0.0, 1000.0);
    s.number("servo_gain_1_s", o.hands.servo_gain_1_s, 0.1, 1000.0);
    s.number("current_filter_hz", o.hands.current_filter_hz, 0.0, 10000.0);
    const YAML::Node types = s.raw_map("types");
    for (auto it = types.begin(); it != types.end(); ++it) {
      const std::string v = it->second.IsScalar() ? it->second.Scalar() : "";
      if (v != "svh" && v != "sih" && v != "none") {
        throw OptionError(src.where(it->second.Mark()) + ": " + src.key("hands.types." + it->first.Scalar()) +
                          ": expected svh, sih or none, found " + describe(it->second));
      }
      o.hands.type_of[it->first.Scalar()] = v;
    }
    s.finish();
  }
  top.finish();
  return o;
}

}  // namespace

SimOptions parse_options(const std::string& yaml_text) {
  const Source src;
  YAML::Node root;
  try {
    root = telemand::config::parse_yaml_text(yaml_text, src.name);
  } catch (const telemand::config::YamlSyntaxError& e) {
    throw OptionError(src.where(e.mark()) + ": invalid YAML: " + e.detail());
  } catch (const telemand::config::ConfigError& e) {
    throw OptionError(e.what());
  }
  return parse_root(root, src);
}

SimOptions parse_options_in(const std::string& file_text, const std::string& file_name, const std::string& key_path) {
  Source src;
  src.name = file_name;
  src.prefix = key_path;
  YAML::Node root;
  try {
    root = telemand::config::parse_yaml_text(file_text, file_name);
  } catch (const telemand::config::YamlSyntaxError& e) {
    throw OptionError(src.where(e.mark()) + ": invalid YAML: " + e.detail());
  } catch (const telemand::config::ConfigError& e) {
    throw OptionError(e.what());
  }
  return parse_root(telemand::config::node_at_path(root, key_path), src);
}

SimOptions parse_options(const tm_backend_config& config) {
  if (config.struct_size > TM_BACKEND_CONFIG_SIZE_1_1 && config.options_source_text != nullptr &&
      config.options_source_name != nullptr && config.options_key_path != nullptr) {
    return parse_options_in(config.options_source_text, config.options_source_name, config.options_key_path);
  }
  return parse_options(config.backend_yaml != nullptr ? config.backend_yaml : "");
}

}  // namespace telemand::sim_ode
