// The shipped ROS 2 .msg files and the IDL the link is generated from describe the same types:
// same fields, order, types and array sizes (ROS 2's rosidl maps uint64 -> unsigned long long,
// uint32 -> unsigned long, float64[N] -> double name[N]). Also the ROS 2 naming conventions.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "telemand/link/link.hpp"

namespace {

struct Field {
  std::string type;  // IDL spelling
  std::string name;
  int array = 0;
  bool operator==(const Field& o) const { return type == o.type && name == o.name && array == o.array; }
};

std::string read(const std::string& path) {
  std::ifstream f(path);
  EXPECT_TRUE(f.good()) << path;
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::vector<Field> msg_fields(const std::string& path) {
  static const std::map<std::string, std::string> kToIdl = {
      {"uint64", "unsigned long long"}, {"uint32", "unsigned long"}, {"float64", "double"}, {"int64", "long long"}};
  std::vector<Field> out;
  std::istringstream in(read(path));
  std::string line;
  const std::regex re(R"(^\s*([a-z0-9]+)(\[(\d+)\])?\s+([a-z][a-z0-9_]*)\s*(#.*)?$)");
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t") == std::string::npos || line[line.find_first_not_of(" \t")] == '#') continue;
    std::smatch m;
    EXPECT_TRUE(std::regex_match(line, m, re)) << path << ": " << line;
    if (m.empty()) continue;
    EXPECT_TRUE(kToIdl.count(m[1])) << m[1];
    out.push_back({kToIdl.at(m[1]), m[4], m[3].matched ? std::stoi(m[3]) : 0});
  }
  return out;
}

std::vector<Field> idl_fields(const std::string& idl, const std::string& type) {
  const auto start = idl.find("struct " + type + " {");
  EXPECT_NE(start, std::string::npos) << type;
  const auto end = idl.find("};", start);
  std::istringstream in(idl.substr(start, end - start));
  std::string line;
  std::getline(in, line);  // struct line
  std::vector<Field> out;
  const std::regex re(R"(^\s*(unsigned long long|unsigned long|long long|double)\s+([a-z][a-z0-9_]*)(\[(\d+)\])?;.*$)");
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    std::smatch m;
    EXPECT_TRUE(std::regex_match(line, m, re)) << type << ": " << line;
    if (m.empty()) continue;
    out.push_back({m[1], m[2], m[4].matched ? std::stoi(m[4]) : 0});
  }
  return out;
}

}  // namespace

TEST(LinkMsgs, RosMsgFilesMatchTheIdl) {
  const std::string src = TELEMAND_SOURCE_DIR;
  const std::string idl = read(src + "/daemon/link/idl/telemand_msgs.idl");
  // ROS 2 DDS naming: package telemand_msgs, modules msg::dds_, struct <Name>_.
  EXPECT_NE(idl.find("module telemand_msgs {"), std::string::npos);
  EXPECT_NE(idl.find("module msg {"), std::string::npos);
  EXPECT_NE(idl.find("module dds_ {"), std::string::npos);
  for (const std::string name : {"TeleopCommand", "AvatarFeedback", "LinkStatus"}) {
    const auto msg = msg_fields(src + "/docs/ros2/telemand_msgs/msg/" + name + ".msg");
    const auto idl_f = idl_fields(idl, name + "_");
    ASSERT_FALSE(msg.empty()) << name;
    ASSERT_EQ(msg.size(), idl_f.size()) << name;
    for (std::size_t i = 0; i < msg.size(); ++i) {
      EXPECT_EQ(msg[i], idl_f[i]) << name << " field " << i << ": msg " << msg[i].type << " " << msg[i].name << "["
                                  << msg[i].array << "] vs idl " << idl_f[i].type << " " << idl_f[i].name << "["
                                  << idl_f[i].array << "]";
    }
    // Every message carries session, sequence and send time first.
    EXPECT_EQ(msg[0].name, "session");
    EXPECT_EQ(msg[1].name, "seq");
    EXPECT_EQ(msg[2].name, "send_time_ns");
    EXPECT_NE(read(src + "/docs/ros2/telemand_msgs/CMakeLists.txt").find("msg/" + name + ".msg"), std::string::npos);
  }
}

TEST(LinkMsgs, TopicNamesFollowRos2) {
  // ROS 2 maps the topic /telemand/left/teleop_command to the DDS topic rt/telemand/left/teleop_command.
  EXPECT_EQ(telemand::daemon::link_command_topic("rt/telemand", "left"), "rt/telemand/left/teleop_command");
  EXPECT_EQ(telemand::daemon::link_feedback_topic("rt/telemand", "right"), "rt/telemand/right/avatar_feedback");
  EXPECT_EQ(telemand::daemon::link_status_topic("rt/telemand"), "rt/telemand/link_status");
}
