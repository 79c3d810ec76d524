// Writing the F/T calibration into the configuration file: a text edit that keeps comments and
// unrelated keys byte-identical, reads back exactly through load_config, and replaces the file
// atomically with a backup.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "telemand/daemon/config_writer.hpp"
#include "telemand/daemon/config.hpp"

using namespace telemand;
using daemon::ConfigWriteError;

namespace fs = std::filesystem;

namespace {

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write(const fs::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary);
  out << s;
}

std::vector<std::string> lines(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

// A scratch copy of config/ (the YAML copied, urdf/ and scenarios/ linked) so load_config works.
struct ConfigCopy {
  fs::path dir, file;
  ConfigCopy() {
    dir = fs::temp_directory_path() / ("telemand_cfgw_" + std::to_string(getpid()) + "_" +
                                       ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir);
    fs::create_directories(dir);
    const fs::path src = fs::path(TELEMAND_SOURCE_DIR) / "config";
    fs::create_directory_symlink(src / "urdf", dir / "urdf");
    fs::create_directory_symlink(src / "scenarios", dir / "scenarios");
    file = dir / "telemand.yaml";
    fs::copy_file(src / "telemand.yaml", file);
  }
  ~ConfigCopy() { fs::remove_all(dir); }
};

rt::FtCalibration estimate() {
  rt::FtCalibration c;
  c.bias_force_N = Eigen::Vector3d(1.2345678901234567, -0.81, 2.5);
  c.bias_torque_Nm = Eigen::Vector3d(0.041, -0.0299999, 1.0 / 3.0);
  c.load_mass_kg = 1.3001234;
  c.load_com_sensor_m = Eigen::Vector3d(1e-5, -0.0021, 0.095);
  return c;
}

void expect_equal(const rt::FtCalibration& a, const rt::FtCalibration& b) {
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(a.bias_force_N[i], b.bias_force_N[i]) << i;
    EXPECT_EQ(a.bias_torque_Nm[i], b.bias_torque_Nm[i]) << i;
    EXPECT_EQ(a.load_com_sensor_m[i], b.load_com_sensor_m[i]) << i;
  }
  EXPECT_EQ(a.load_mass_kg, b.load_mass_kg);
}

}  // namespace

TEST(ConfigWriter, FormatExactRoundTrips) {
  EXPECT_EQ(daemon::format_exact(1.2), "1.2");
  EXPECT_EQ(daemon::format_exact(0.095), "0.095");
  EXPECT_EQ(daemon::format_exact(-3.0), "-3.0");
  EXPECT_EQ(daemon::format_exact(1e-5), "1e-05");
  for (double x : {1.0 / 3.0, 0.1 + 0.2, -1.2345678901234567e-7, 123456.789}) {
    EXPECT_EQ(std::stod(daemon::format_exact(x)), x);
  }
}

TEST(ConfigWriter, DefaultConfigKeepsCommentsAndOtherKeysAndReadsBackTheEstimate) {
  ConfigCopy c;
  const std::string before = read(c.file);
  const rt::FtCalibration cal = estimate();
  daemon::write_ft_calibration(c.file.string(), "avatar_right", cal,
                               "calibrated by telemandctl calibrate ft: 20 poses, residual RMS 0.013 N / 0.0003 Nm");
  const std::string after = read(c.file);
  EXPECT_EQ(read(c.file.string() + ".bak"), before) << "previous file kept as .bak";

  // Values read back exactly through the daemon's own loader; the load is no longer from the URDF.
  const daemon::DaemonConfig cfg = daemon::load_config(c.file.string());
  const auto& ar = cfg.arms[static_cast<std::size_t>(shm::ArmId::kAvatarRight)];
  expect_equal(ar.ft, cal);
  EXPECT_FALSE(ar.ft_from_urdf);
  // The other arms are as before.
  const daemon::DaemonConfig cfg0 = daemon::load_config(c.file.string() + ".bak");
  for (auto id : {shm::ArmId::kOperatorLeft, shm::ArmId::kOperatorRight, shm::ArmId::kAvatarLeft}) {
    const auto i = static_cast<std::size_t>(id);
    expect_equal(cfg.arms[i].ft, cfg0.arms[i].ft);
    EXPECT_EQ(cfg.arms[i].ft_from_urdf, cfg0.arms[i].ft_from_urdf);
  }

  // Line by line: the old file is the new one minus the changed/added ft_calibration lines of
  // avatar_right, in the same order, byte-identical; every comment survives.
  const auto old_l = lines(before), new_l = lines(after);
  ASSERT_EQ(new_l.size(), old_l.size() + 3) << after;  // note, mass_kg, com_m added
  std::size_t block = 0;
  for (std::size_t i = 0; i < new_l.size(); ++i) {
    if (new_l[i] == "  avatar_right:") block = i;
  }
  ASSERT_GT(block, 0u);
  // Expected block, worked out by hand from the estimate (shortest exact decimals).
  const std::vector<std::string> expected_block = {
      "    ft_calibration:                       # sim_ode's nominal sensor bias (docs/sim_ode.md)",
      "      # calibrated by telemandctl calibrate ft: 20 poses, residual RMS 0.013 N / 0.0003 Nm",
      "      bias_force_N: [1.2345678901234567, -0.81, 2.5]",
      "      bias_torque_Nm: [0.041, -0.0299999, 0.3333333333333333]",
      "      mass_kg: 1.3001234",
      "      com_m: [1e-05, -0.0021, 0.095]",
  };
  std::size_t ft = 0;
  for (std::size_t i = block; i < new_l.size(); ++i) {
    if (new_l[i].find("ft_calibration:") != std::string::npos) {
      ft = i;
      break;
    }
  }
  ASSERT_GT(ft, block);
  for (std::size_t k = 0; k < expected_block.size(); ++k) EXPECT_EQ(new_l[ft + k], expected_block[k]);
  std::vector<std::string> new_without;
  for (std::size_t i = 0; i < new_l.size(); ++i) {
    if (i > ft && i < ft + expected_block.size()) continue;
    new_without.push_back(new_l[i]);
  }
  std::vector<std::string> old_without;
  for (std::size_t i = 0; i < old_l.size(); ++i) {
    if (i > ft && i < ft + 3) continue;  // the old bias_force_N and bias_torque_Nm lines
    old_without.push_back(old_l[i]);
  }
  EXPECT_EQ(new_without, old_without);
  for (const auto& l : old_l) {
    if (l.find('#') != std::string::npos) {
      EXPECT_NE(after.find(l), std::string::npos) << "comment lost: " << l;
    }
  }
}

TEST(ConfigWriter, SecondCalibrationUpdatesInPlace) {
  ConfigCopy c;
  rt::FtCalibration cal = estimate();
  daemon::write_ft_calibration(c.file.string(), "avatar_left", cal, "calibrated first");
  const std::string first = read(c.file);
  cal.load_mass_kg = 0.7;
  cal.bias_force_N.x() = -0.25;
  daemon::write_ft_calibration(c.file.string(), "avatar_left", cal, "calibrated second");
  const std::string second = read(c.file);
  EXPECT_EQ(read(c.file.string() + ".bak"), first);
  EXPECT_EQ(lines(second).size(), lines(first).size()) << "same keys, values replaced, note replaced";
  EXPECT_EQ(second.find("calibrated first"), std::string::npos);
  EXPECT_NE(second.find("      # calibrated second\n"), std::string::npos);
  EXPECT_NE(second.find("      mass_kg: 0.7\n"), std::string::npos);
  expect_equal(daemon::load_config(c.file.string()).arms[static_cast<std::size_t>(shm::ArmId::kAvatarLeft)].ft, cal);
}

TEST(ConfigWriter, TextEditsOfOtherShapes) {
  const rt::FtCalibration cal = estimate();
  // No ft_calibration block: appended at the end of the arm's block, before the comments that
  // introduce the next arm; four-space indentation followed.
  const std::string no_block =
      "arms:\n"
      "    a1:\n"
      "        urdf: x.urdf   # model\n"
      "\n"
      "    # next arm\n"
      "    a2:\n"
      "        urdf: y.urdf\n";
  EXPECT_EQ(daemon::set_ft_calibration_text(no_block, "a1", cal),
            "arms:\n"
            "    a1:\n"
            "        urdf: x.urdf   # model\n"
            "        ft_calibration:\n"
            "            bias_force_N: [1.2345678901234567, -0.81, 2.5]\n"
            "            bias_torque_Nm: [0.041, -0.0299999, 0.3333333333333333]\n"
            "            mass_kg: 1.3001234\n"
            "            com_m: [1e-05, -0.0021, 0.095]\n"
            "\n"
            "    # next arm\n"
            "    a2:\n"
            "        urdf: y.urdf\n");
  // Flow style: rewritten as a block, its comment kept.
  const std::string flow =
      "arms:\n"
      "  a1:\n"
      "    ft_calibration: {bias_force_N: [0, 0, 0], mass_kg: 1}  # old\n"
      "    urdf: x.urdf\n";
  EXPECT_EQ(daemon::set_ft_calibration_text(flow, "a1", cal, "calibrated now"),
            "arms:\n"
            "  a1:\n"
            "    ft_calibration:  # old\n"
            "      # calibrated now\n"
            "      bias_force_N: [1.2345678901234567, -0.81, 2.5]\n"
            "      bias_torque_Nm: [0.041, -0.0299999, 0.3333333333333333]\n"
            "      mass_kg: 1.3001234\n"
            "      com_m: [1e-05, -0.0021, 0.095]\n"
            "    urdf: x.urdf\n");
  // Block sequences replaced by one flow sequence (compact and indented forms), other keys kept,
  // CRLF line ends and a missing final newline kept.
  const std::string seqs =
      "arms:\r\n"
      "  a1:\r\n"
      "    ft_calibration:\r\n"
      "      bias_force_N:\r\n"
      "      - 1\r\n"
      "      - 2\r\n"
      "      - 3\r\n"
      "      extra: keep   # unrelated\r\n"
      "      bias_torque_Nm:\r\n"
      "        - 4\r\n"
      "        - 5\r\n"
      "        - 6\r\n"
      "      com_m: [0, 0, 0]  # centre\r\n"
      "      mass_kg: 2";
  EXPECT_EQ(daemon::set_ft_calibration_text(seqs, "a1", cal),
            "arms:\r\n"
            "  a1:\r\n"
            "    ft_calibration:\r\n"
            "      bias_force_N: [1.2345678901234567, -0.81, 2.5]\r\n"
            "      extra: keep   # unrelated\r\n"
            "      bias_torque_Nm: [0.041, -0.0299999, 0.3333333333333333]\r\n"
            "      com_m: [1e-05, -0.0021, 0.095]  # centre\r\n"
            "      mass_kg: 1.3001234");
}

TEST(ConfigWriter, RefusesWhatItCannotEdit) {
  const rt::FtCalibration cal = estimate();
  auto expect_error = [&](const std::string& text, const std::string& arm, const std::string& needle) {
    try {
      daemon::set_ft_calibration_text(text, arm, cal, {}, "f.yaml");
      ADD_FAILURE() << "no error, expected " << needle;
    } catch (const ConfigWriteError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_error("instance: x\n", "a1", "f.yaml: no top-level key 'arms'");
  expect_error("arms:\n  a2:\n    urdf: x\n", "a1", "f.yaml:1: arms.a1: not found");
  expect_error("arms: {a1: {urdf: x}}\n", "a1", "f.yaml:1: arms: a block map expected");
  expect_error("arms:\n  a1: {urdf: x}\n", "a1", "f.yaml:2: arms.a1: a block map expected");
  expect_error("arms:\n  a1:\n    ft_calibration: {bias_force_N: [0, 0, 0], gain: 2}\n", "a1", "unknown key 'gain'");
}

TEST(ConfigWriter, AtomicReplaceFollowsSymlinksKeepsModeAndBackup) {
  ConfigCopy c;
  const fs::path real = c.dir / "real.yaml";
  write(real, "old\n");
  ASSERT_EQ(::chmod(real.c_str(), 0640), 0);
  const fs::path link = c.dir / "link.yaml";
  fs::create_symlink(real, link);
  daemon::replace_file_atomically(link.string(), "new\n");
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(read(real), "new\n");
  EXPECT_EQ(read(c.dir / "real.yaml.bak"), "old\n");
  struct stat st {};
  ASSERT_EQ(::stat(real.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0640u);
  // No temp files left behind.
  for (const auto& e : fs::directory_iterator(c.dir)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp."), std::string::npos) << e.path();
  }
  // A missing file is an error naming it; nothing is created.
  EXPECT_THROW(daemon::replace_file_atomically((c.dir / "missing.yaml").string(), "x"), ConfigWriteError);
  EXPECT_FALSE(fs::exists(c.dir / "missing.yaml"));
}
