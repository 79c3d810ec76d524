// sim_ode options (tm_backend_config: the options' source or backend_yaml), documented key by key
// in docs/sim_ode.md.
// Parsing is setup code, through config::MapReader (telemand/config/yaml_reader.hpp): unknown
// keys and bad values throw OptionError with the reader's message (file:line:col, key path).
#pragma once

#include <Eigen/Core>
#include <array>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "telemand/plugins/backend_abi.h"

namespace telemand::sim_ode {

class OptionError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct WorldOptions {
  double step_s = 0.001;  // ODE step; host steps of other lengths are split/accumulated
  double erp = 0.2;       // joint error reduction
  double cfm = 1e-10;     // joint constraint force mixing (stiff joints)
  int max_substeps = 20;  // per step() call; more pending time is dropped (TM_DEGRADED)
};

struct ContactOptions {
  double stiffness_N_m = 2.0e5;  // per contact point
  double damping_Ns_m = 2.0e3;
  double mu = 0.8;  // Coulomb friction (friction pyramid, dContactApprox1)
  int max_per_pair = 4;
  int max_contacts = 256;  // per world and step (feedback pool size)
};

struct ArmOptions {
  std::string friction = "auto";  // auto | gaz | viscous | none
  double friction_scale = 1.0;
  double viscous_Nms_rad = 0.1;
  double tau_measured_noise_Nm = 0.0;
  double tau_ext_noise_Nm = 0.02;
  double F_ext_damping = 0.01;        // lambda of the damped pseudo-inverse
  double default_tool_mass_kg = 0.3;  // tool body created when nothing with mass hangs below ft_link
  double default_tool_radius_m = 0.03;
  bool static_collision = false;  // arms vs their own URDF's fixed parts (torso, station)
  bool arm_arm_collision = true;  // between different arms of one world
};

struct FtOptions {
  double rate_hz = 500.0;
  double lowpass_hz = 15.0;  // 2nd-order Butterworth at rate_hz; 0 = off
  std::array<double, 6> noise_std{0.035, 0.035, 0.15, 0.002, 0.002, 0.001};
  double noise_scale = 1.0;
  bool bias = true;
  std::array<double, 6> bias_nominal{1.2, -0.8, 2.5, 0.04, -0.03, 0.015};
  std::array<double, 2> bias_offset_std{1.0, 0.02};     // N, Nm per axis, drawn per start
  std::array<double, 2> bias_drift_std{0.005, 0.0001};  // N/sqrt(s), Nm/sqrt(s) random walk
  std::array<double, 2> resolution{1e-4, 1e-5};         // N, Nm; 0 = no quantisation
};

struct SideWorldOptions {
  Eigen::Vector3d root_xyz_m{0.0, 0.0, 1.10};  // root (common) frame in the world (floor z = 0)
  Eigen::Vector3d root_rpy_rad{0.0, 0.0, 0.0};
};

struct TableOptions {
  bool enabled = true;
  std::optional<double> top_z_m;               // common frame; default: palms' start - clearance
  double clearance_m = 0.11;                   // default palm height above the table top
  std::optional<Eigen::Vector2d> center_xy_m;  // common frame; default from the palms
  Eigen::Vector2d size_xy_m{0.8, 1.4};
};

struct ObjectOptions {
  bool enabled = true;
  std::optional<Eigen::Vector2d> xy_m;  // common frame, on the table; default between the hands
  double yaw_rad = 0.0;
  double mass_kg = 0.0;
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();  // vase: radius, height, -; bar: box;
                                                     // hole_part: outer side, hole side, height
};

/// A static box in the avatar world (a wall for the "high-five" safety-stop scenario).
struct ObstacleOptions {
  std::string name;
  Eigen::Vector3d size_m = Eigen::Vector3d::Zero();   // box edge lengths
  Eigen::Vector3d xyz_m = Eigen::Vector3d::Zero();    // centre, common (root) frame
  Eigen::Vector3d rpy_rad = Eigen::Vector3d::Zero();  // orientation, common frame
  std::optional<double> mu;                           // Coulomb friction; default contact.mu
};

/// An object rigidly held by an avatar hand: part of the tool body beyond the wrist sensor.
struct HeldObjectOptions {
  bool enabled = false;
  std::string shape = "cylinder";            // cylinder | box
  Eigen::Vector3d size_m{0.045, 0.20, 0.0};  // cylinder: radius, height, -; box: x y z
  double mass_kg = 0.4;
  std::string arm;                                               // avatar arm name; default the first
  std::optional<Eigen::Vector3d> offset_xyz_m;                   // object centre in the hand (palm) frame
  Eigen::Vector3d offset_rpy_rad{0.0, 1.5707963267948966, 0.0};  // object axes in the hand frame
};

struct AvatarWorldOptions : SideWorldOptions {
  TableOptions table;
  ObjectOptions vase, bar, hole_part;
  std::vector<ObstacleOptions> obstacles;
  HeldObjectOptions held_object;
};

struct HumanOptions {
  double K_t_N_m = 400.0;
  double D_t_Ns_m = 40.0;
  double K_r_Nm_rad = 20.0;
  double D_r_Nms_rad = 1.0;
  double force_limit_N = 100.0;
  double torque_limit_Nm = 8.0;
  std::map<std::string, std::string> hand_of;  // arm name -> "left" | "right" (default: by name)
};

struct GloveOptions {
  double rate_hz = 200.0;
  double brake_engage_level = 0.5;  // a brake command >= this blocks the finger's flexion
};

struct HandsOptions {
  bool enabled = true;                         // simulated hands on the avatar arms
  double rate_hz = 100.0;                      // hand state (positions, currents) sample rate
  std::map<std::string, std::string> type_of;  // arm name -> svh | sih | none (default: by name/side)
  double finger_mu = 1.0;                      // finger pads' Coulomb friction
  double current_noise_mA = 2.0;               // white noise on the motor currents
  double servo_gain_1_s = 20.0;                // free-motion position servo gain
  double current_filter_hz = 20.0;             // low-pass of the current reading (0: off)
};

struct SimOptions {
  WorldOptions world;
  ContactOptions contact;
  ArmOptions arm;
  FtOptions ft;
  SideWorldOptions operator_world;
  AvatarWorldOptions avatar_world;
  HumanOptions human;
  GloveOptions glove;
  HandsOptions hands;
};

/// Parses the option YAML (empty text: all defaults). Throws OptionError
/// "sim_ode options:<line>:<col>: <key>: expected ..., found ..." / "...: unknown key; ...".
SimOptions parse_options(const std::string& yaml_text);

/// Parses the options at `key_path` ("backend.options") of a whole configuration file's text
/// (absent or empty: all defaults). Throws OptionError
/// "<file_name>:<line>:<col>: <key_path>.<key>: expected ..., found ..." at the file's own positions.
SimOptions parse_options_in(const std::string& file_text, const std::string& file_name, const std::string& key_path);

/// The options of a backend configuration: from the options' source (the configuration file's
/// text, name and key path, ABI 1.2) when the host gives it and it holds what backend_yaml holds,
/// else from backend_yaml (config::read_options_node()).
SimOptions parse_options(const tm_backend_config& config);

}  // namespace telemand::sim_ode
