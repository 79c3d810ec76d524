// Writes calibration results back into the configuration file by editing its TEXT: comments, key
// order and every unrelated line stay byte-identical; only the lines of arms.<arm>.ft_calibration
// change (values replaced in place, missing keys added, the block added if absent). The file is
// replaced atomically (temp file in the same directory, fsync, rename, directory fsync) and the
// previous version is kept as <file>.bak. Setup/non-realtime code; throws ConfigWriteError.
#pragma once

#include <stdexcept>
#include <string>

#include "telemand/rt/control_common.hpp"

namespace telemand::daemon {

class ConfigWriteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Shortest decimal text that parses back to exactly x ("1.2", "0.095", "-3.0000000000000004").
std::string format_exact(double x);

/// `text` with arms.<arm>.ft_calibration set to `cal`: bias_force_N, bias_torque_Nm, mass_kg, com_m
/// (flow sequences, exact round trip). A `note` (if not empty) becomes a comment line
/// "# <note>" opening the block, replacing an earlier one written the same way (it starts with
/// "# calibrated"). Block-style YAML only for `arms` and the arm; a flow-style ft_calibration is
/// rewritten in block style. Throws ConfigWriteError naming the line and what was not found.
std::string set_ft_calibration_text(const std::string& text, const std::string& arm, const rt::FtCalibration& cal,
                                    const std::string& note = {}, const std::string& file_name = "config");

/// Replaces the file at `path` (symbolic links followed: the target is replaced) with `content`:
/// writes "<dir>/.<name>.tmp.<pid>" with the original's permission bits, fsyncs it, copies the
/// current file to "<path>.bak" the same way (if it exists and keep_backup), renames the temp file
/// over the original and fsyncs the directory. Throws ConfigWriteError with the failing step and
/// errno text; the original stays untouched on failure.
void replace_file_atomically(const std::string& path, const std::string& content, bool keep_backup = true);

/// Reads the config file, sets the arm's ft_calibration (set_ft_calibration_text) and replaces the
/// file atomically with a backup.
void write_ft_calibration(const std::string& config_file, const std::string& arm, const rt::FtCalibration& cal,
                          const std::string& note);

}  // namespace telemand::daemon
