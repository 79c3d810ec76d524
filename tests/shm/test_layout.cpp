// Layout tables and fingerprints (docs/shm.md "Fingerprints"). Offsets below are summed by hand
// from the field sizes in records.hpp; FNV-1a vectors are the published reference values.
#include <gtest/gtest.h>

#include <cstddef>
#include <set>
#include <string>
#include <vector>

#include "telemand/shm/layout.hpp"
#include "telemand/shm/segment.hpp"

namespace telemand::shm {
namespace {

const FieldInfo& field(const char* record, const char* name) {
  const RecordLayout* l = find_layout(record);
  EXPECT_NE(l, nullptr) << record;
  for (const FieldInfo& f : l->fields) {
    if (std::string(f.name) == name) return f;
  }
  ADD_FAILURE() << record << "." << name << " not in the table";
  static const FieldInfo none{"", 0, 0, "", ElemType::kU8, 0};
  return none;
}

TEST(Fnv1a, MatchesReferenceVectors) {
  // From the FNV reference (isthe.com/chongo/tech/comp/fnv), 64-bit FNV-1a.
  EXPECT_EQ(fnv1a64(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(fnv1a64("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(fnv1a64("foobar"), 0x85944171f73967e8ULL);
}

TEST(Layout, HandComputedOffsets) {
  // ArmSample: 8+8+4*4 = 32 bytes of scalars, then 3 x f64[8] (192) -> tau_terms at 224,
  // 8 x 8 doubles (512) -> alpha at 736, beta at 800, d_pos at 808, d_vel at 872, p_hand at 936,
  // quat 960, p_goal 992, quat_goal 1016, F_hand 1048, F_feedback 1096, q_model 1144,
  // dq_model 1208, F_diff 1272, observer_amplitude 1296, observer_v 1320, four u32 from 1328,
  // wake_latency 1344, compute 1352, overruns 1360, reserved0 1368, push_budget_scale 1376,
  // feedforward_gate 1384, then eight f64[2] (16 each) of the passivity layer from 1392
  // (energy_in_J .. drift at 1504), size 1520.
  EXPECT_EQ(field("ArmSample", "q_rad").offset, 32u);
  EXPECT_EQ(field("ArmSample", "tau_terms_Nm").offset, 224u);
  EXPECT_EQ(field("ArmSample", "tau_terms_Nm").size, 512u);
  EXPECT_EQ(field("ArmSample", "alpha").offset, 736u);
  EXPECT_EQ(field("ArmSample", "beta").offset, 800u);
  EXPECT_EQ(field("ArmSample", "d_pos_rad").offset, 808u);
  EXPECT_EQ(field("ArmSample", "p_common_hand").offset, 936u);
  EXPECT_EQ(field("ArmSample", "F_feedback_hand").offset, 1096u);
  EXPECT_EQ(field("ArmSample", "q_model_rad").offset, 1144u);
  EXPECT_EQ(field("ArmSample", "observer_v").offset, 1320u);
  EXPECT_EQ(field("ArmSample", "stop_reason").offset, 1336u);
  EXPECT_EQ(field("ArmSample", "wake_latency_ns").offset, 1344u);
  EXPECT_EQ(field("ArmSample", "reserved0").offset, 1368u);
  EXPECT_EQ(field("ArmSample", "push_budget_scale").offset, 1376u);
  EXPECT_EQ(field("ArmSample", "feedforward_gate").offset, 1384u);
  EXPECT_EQ(field("ArmSample", "energy_in_J").offset, 1392u);
  EXPECT_EQ(field("ArmSample", "energy_observed_J").offset, 1456u);
  EXPECT_EQ(field("ArmSample", "drift").offset, 1504u);
  EXPECT_EQ(find_layout("ArmSample")->size, 1520u);
  EXPECT_EQ(field("TeleopCommand", "glove_q_rad").offset, 128u);  // 24 + 3*8+4*8+6*8 = 128
  EXPECT_EQ(field("AvatarFeedback", "n_hand_channels").offset, 280u);
  EXPECT_EQ(field("TeleopCommand", "energy_in_J").offset, 288u);  // 128 + 20*8
  EXPECT_EQ(field("TeleopCommand", "energy_out_J").offset, 304u);
  EXPECT_EQ(field("AvatarFeedback", "energy_in_J").offset, 288u);  // after stop_reason at 284
  EXPECT_EQ(field("AvatarFeedback", "energy_out_J").offset, 304u);
  // ArmThreadStatus: 4 u32/i32 (16) + 8 u64 (64) = 80, deadline_misses at 80, then three u64[5]
  // (40 bytes each) at 88, 128, 168: size 208.
  EXPECT_EQ(field("ArmThreadStatus", "deadline_misses").offset, 80u);
  EXPECT_EQ(field("ArmThreadStatus", "stage_p50_ns").offset, 88u);
  EXPECT_EQ(field("ArmThreadStatus", "stage_p99_ns").offset, 128u);
  EXPECT_EQ(field("ArmThreadStatus", "stage_max_ns").offset, 168u);
  EXPECT_EQ(field("ArmThreadStatus", "stage_max_ns").size, 40u);
  EXPECT_EQ(find_layout("ArmThreadStatus")->size, 208u);
  EXPECT_EQ(field("DaemonStatus", "arms").offset, 48u);
  EXPECT_EQ(field("DaemonStatus", "config_path").offset, 880u);  // 48 + 4*208
  EXPECT_EQ(field("SegmentHeader", "instance").offset, 56u);
  EXPECT_EQ(field("SegmentHeader", "heartbeat_ns").offset, 128u);
  EXPECT_EQ(field("SegmentHeader", "state").offset, 136u);
  EXPECT_EQ(field("RingHeader", "write_index").offset, 64u);
  EXPECT_EQ(field("RingDirectoryEntry", "flags").offset, 60u);
}

TEST(Layout, TablesTileEveryStruct) {
  std::vector<RecordLayout> all(record_layouts().begin(), record_layouts().end());
  all.insert(all.end(), control_layouts().begin(), control_layouts().end());
  EXPECT_EQ(record_layouts().size(), 12u);  // records.hpp: 9 ring records and the 3 nested ones
  for (const RecordLayout& l : all) {
    std::uint32_t at = 0;
    std::set<std::string> names;
    for (const FieldInfo& f : l.fields) {
      EXPECT_EQ(f.offset, at) << l.name << "." << f.name;
      EXPECT_TRUE(names.insert(f.name).second) << l.name << "." << f.name;
      at += f.size;
    }
    EXPECT_EQ(at, l.size) << l.name;
  }
  EXPECT_EQ(find_layout("ArmSample")->size, sizeof(ArmSample));
  EXPECT_EQ(find_layout("DaemonStatus")->size, sizeof(DaemonStatus));
  EXPECT_EQ(find_layout("NoSuchThing"), nullptr);
}

TEST(Layout, DescriptionIsTheDocumentedText) {
  const std::string expected =
      "Request 128\n"
      "0 8 u64 stamp_ns\n"
      "8 8 u64 id\n"
      "16 4 u32 type\n"
      "20 4 u32 arm\n"
      "24 4 u32 sender_pid\n"
      "28 4 u32 reserved0\n"
      "32 96 char[96] arg\n";
  EXPECT_EQ(layout_description(*find_layout("Request")), expected);
  EXPECT_EQ(record_fingerprint<Request>(), fnv1a64(expected));
}

TEST(Layout, RecordFingerprintsAreHashesOfTheirDescriptions) {
  EXPECT_EQ(record_fingerprint<ArmSample>(), fnv1a64(layout_description(*find_layout("ArmSample"))));
  EXPECT_EQ(record_fingerprint<TeleopCommand>(), fnv1a64(layout_description(*find_layout("TeleopCommand"))));
  EXPECT_EQ(record_fingerprint<Event>(), fnv1a64(layout_description(*find_layout("Event"))));
  // A record with a nested record hashes the nested description after its own.
  EXPECT_EQ(record_fingerprint<DaemonStatus>(), fnv1a64(layout_description(*find_layout("DaemonStatus")) +
                                                        layout_description(*find_layout("ArmThreadStatus"))));
  EXPECT_EQ(record_fingerprint<LinkQuality>(), fnv1a64(layout_description(*find_layout("LinkQuality")) +
                                                       layout_description(*find_layout("LinkRxFigures"))));
  EXPECT_EQ(record_fingerprint<DeviceTable>(), fnv1a64(layout_description(*find_layout("DeviceTable")) +
                                                       layout_description(*find_layout("DeviceRecord"))));
  std::set<std::uint64_t> distinct = {record_fingerprint<TeleopCommand>(), record_fingerprint<AvatarFeedback>(),
                                      record_fingerprint<ArmSample>(),     record_fingerprint<SimProbe>(),
                                      record_fingerprint<DaemonStatus>(),  record_fingerprint<Event>(),
                                      record_fingerprint<Request>(),       record_fingerprint<DeviceTable>()};
  EXPECT_EQ(distinct.size(), 8u);
}

TEST(Layout, LayoutFingerprintCoversVersionControlStructsAndRecords) {
  std::string text = "telemand layout " + std::to_string(kLayoutVersion) + "\n";
  for (const RecordLayout& l : control_layouts()) text += layout_description(l);
  for (const RecordLayout& l : record_layouts()) text += layout_description(l);
  EXPECT_EQ(layout_fingerprint(), fnv1a64(text));
  // Another version number alone gives another fingerprint.
  std::string v2 = "telemand layout " + std::to_string(kLayoutVersion + 1) + "\n" + text.substr(text.find('\n') + 1);
  EXPECT_NE(fnv1a64(v2), layout_fingerprint());
}

// A record shaped like Event but with two fields swapped, and one with a field widened:
// each would be a layout change, and each changes the fingerprint.
struct EventSwapped {
  std::uint64_t stamp_ns;
  std::uint32_t severity;  // swapped with arm
  std::uint32_t arm;
  std::uint32_t code, from_state, to_state, reserved0;
  char text[96];
};
struct EventWider {
  std::uint64_t stamp_ns;
  std::uint32_t arm, severity, code, from_state, to_state, reserved0;
  char text[104];
};

template <class S>
std::vector<FieldInfo> event_like_fields(std::uint32_t text_size) {
  return {
      {"stamp_ns", offsetof(S, stamp_ns), 8, "u64", ElemType::kU64, 1},
      {"arm", offsetof(S, arm), 4, "u32", ElemType::kU32, 1},
      {"severity", offsetof(S, severity), 4, "u32", ElemType::kU32, 1},
      {"code", offsetof(S, code), 4, "u32", ElemType::kU32, 1},
      {"from_state", offsetof(S, from_state), 4, "u32", ElemType::kU32, 1},
      {"to_state", offsetof(S, to_state), 4, "u32", ElemType::kU32, 1},
      {"reserved0", offsetof(S, reserved0), 4, "u32", ElemType::kU32, 1},
      {"text", offsetof(S, text), text_size, text_size == 96 ? "char[96]" : "char[104]", ElemType::kChar, text_size},
  };
}

TEST(Layout, FingerprintChangesWhenTheLayoutWouldChange) {
  auto same = event_like_fields<Event>(96);
  const RecordLayout same_layout{"Event", sizeof(Event), same};
  EXPECT_EQ(fingerprint_of(same_layout), record_fingerprint<Event>());  // helper reproduces the real one

  auto swapped = event_like_fields<EventSwapped>(96);
  const RecordLayout swapped_layout{"Event", sizeof(EventSwapped), swapped};
  EXPECT_NE(fingerprint_of(swapped_layout), record_fingerprint<Event>());

  auto wider = event_like_fields<EventWider>(104);
  const RecordLayout wider_layout{"Event", sizeof(EventWider), wider};
  EXPECT_NE(fingerprint_of(wider_layout), record_fingerprint<Event>());

  const RecordLayout renamed{"EventV2", sizeof(Event), same};
  EXPECT_NE(fingerprint_of(renamed), record_fingerprint<Event>());
}

}  // namespace
}  // namespace telemand::shm
