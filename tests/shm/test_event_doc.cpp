// docs/shm.md "Event codes" must list exactly the event codes of shm/events.hpp with their names:
// every row of its `| code | name | ... |` table is a code of event_codes() with that name, and
// every code of event_codes() has a row.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "telemand/shm/events.hpp"

namespace telemand::shm {
namespace {

std::vector<std::string> cells(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  std::getline(ss, cell, '|');  // text before the first '|'
  while (std::getline(ss, cell, '|')) {
    const auto b = cell.find_first_not_of(' ');
    const auto e = cell.find_last_not_of(' ');
    std::string c = b == std::string::npos ? "" : cell.substr(b, e - b + 1);
    std::string stripped;
    for (char ch : c) {
      if (ch != '`') stripped += ch;
    }
    out.push_back(stripped);
  }
  return out;
}

bool is_number(const std::string& s) {
  return !s.empty() && s.find_first_not_of("0123456789") == std::string::npos;
}

// code -> name from the table under "### Event codes" (up to the next heading).
std::map<std::uint32_t, std::string> doc_event_codes(const std::string& text, int& duplicates) {
  std::map<std::uint32_t, std::string> out;
  std::stringstream ss(text);
  std::string line;
  bool in_section = false;
  while (std::getline(ss, line)) {
    if (line.rfind("#", 0) == 0) {
      in_section = line == "### Event codes";
      continue;
    }
    if (!in_section || line.empty() || line[0] != '|') continue;
    const auto c = cells(line);
    if (c.size() < 2 || !is_number(c[0])) continue;
    const auto code = static_cast<std::uint32_t>(std::stoul(c[0]));
    if (!out.emplace(code, c[1]).second) ++duplicates;
  }
  return out;
}

TEST(EventDoc, TableListsExactlyTheCodesOfTheCode) {
  std::ifstream in(std::string(TELEMAND_SOURCE_DIR) + "/docs/shm.md");
  ASSERT_TRUE(in) << "docs/shm.md missing";
  std::stringstream buf;
  buf << in.rdbuf();
  int duplicates = 0;
  const auto doc = doc_event_codes(buf.str(), duplicates);
  ASSERT_FALSE(doc.empty()) << "docs/shm.md has no table under '### Event codes'";
  EXPECT_EQ(duplicates, 0) << "a code is listed twice in docs/shm.md";

  for (const EventCodeInfo& e : event_codes()) {
    const auto it = doc.find(e.code);
    ASSERT_NE(it, doc.end()) << "docs/shm.md 'Event codes' has no row for code " << e.code << " (" << e.name << ")";
    EXPECT_EQ(it->second, e.name) << "code " << e.code;
  }
  for (const auto& [code, name] : doc) {
    EXPECT_STRNE(event_code_name(code), "unknown")
        << "docs/shm.md lists code " << code << " (" << name << ") that shm/events.hpp does not have";
  }
  EXPECT_EQ(doc.size(), event_codes().size());
}

TEST(EventDoc, NamesAreUniqueAndUnknownCodesHaveNoName) {
  std::map<std::string, std::uint32_t> names;
  for (const EventCodeInfo& e : event_codes()) {
    EXPECT_TRUE(names.emplace(e.name, e.code).second) << "name " << e.name << " used twice";
    EXPECT_STREQ(event_code_name(e.code), e.name);
  }
  EXPECT_STREQ(event_code_name(0), "unknown");
  EXPECT_STREQ(event_code_name(99), "unknown");
  EXPECT_STREQ(event_code_name(kEventModeChanged), "mode_changed");
  EXPECT_STREQ(event_code_name(kEventAckAccepted), "ack");
}

}  // namespace
}  // namespace telemand::shm
