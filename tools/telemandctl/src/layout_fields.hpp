// Fields a record has in the shm layout tables (shm/include/telemand/shm/layout.hpp) that the
// hand-written visitors of fields.hpp do not name. They are found by name and offset in the
// tables, never by offsets written here, so a record that gained fields (a newer layout this
// build was compiled against) is still recorded, printed and shown in full.
#pragma once

#include <cstdint>
#include <cstring>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "telemand/shm/layout.hpp"

namespace telemandctl::fields {

namespace shm = telemand::shm;

/// Records every column stem a visitor is given (the names fields.hpp covers).
struct NameCollector {
  std::set<std::string, std::less<>> names;
  template <class I>
  void integer(std::string_view name, I) {
    names.emplace(name);
  }
  void real(std::string_view name, double) { names.emplace(name); }
  void reals(std::string_view name, const double*, std::size_t, const char* const*) { names.emplace(name); }
  void label(std::string_view name, std::string_view) { names.emplace(name); }
  void text(std::string_view name, std::string_view) { names.emplace(name); }
};

/// The fields of `layout_name` not in `covered`, in layout order; reserved and padding fields
/// and nested structs are left out.
inline std::vector<const shm::FieldInfo*> extra_fields(const char* layout_name,
                                                       const std::set<std::string, std::less<>>& covered) {
  std::vector<const shm::FieldInfo*> out;
  const shm::RecordLayout* layout = shm::find_layout(layout_name);
  if (layout == nullptr) return out;
  for (const shm::FieldInfo& f : layout->fields) {
    const std::string_view name(f.name);
    if (covered.count(name) != 0 || name.rfind("reserved", 0) == 0 || name.rfind("_pad", 0) == 0) continue;
    if (f.elem == shm::ElemType::kStruct || f.elem == shm::ElemType::kU8) continue;
    out.push_back(&f);
  }
  return out;
}

/// Column suffixes for an array field: x/y/z for 3 values, fx..tz for a 6-value wrench ("F_"),
/// w/x/y/z for a quaternion ("quat"), else the index (nullptr).
inline const char* const* suffixes_for(const shm::FieldInfo& f) {
  static constexpr const char* kXyz3[] = {"x", "y", "z"};
  static constexpr const char* kWrench6[] = {"fx", "fy", "fz", "tx", "ty", "tz"};
  static constexpr const char* kWxyz4[] = {"w", "x", "y", "z"};
  const std::string_view name(f.name);
  if (f.count == 3) return kXyz3;
  if (f.count == 6 && name.rfind("F_", 0) == 0) return kWrench6;
  if (f.count == 4 && name.rfind("quat", 0) == 0) return kWxyz4;
  return nullptr;
}

/// Visits one scalar or scalar-array field whose bytes start at p, under the column stem `name`.
/// Nested records and padding are not visited.
template <class V>
void visit_field(const unsigned char* p, const shm::FieldInfo& f, const std::string& name, V& v) {
  switch (f.elem) {
    case shm::ElemType::kF64: {
      constexpr std::uint32_t kMaxValues = 64;
      double values[kMaxValues];
      const std::uint32_t n = f.count < kMaxValues ? f.count : kMaxValues;
      std::memcpy(values, p, n * sizeof(double));
      if (f.count == 1) {
        v.real(name, values[0]);
      } else {
        v.reals(name, values, n, suffixes_for(f));
      }
      break;
    }
    case shm::ElemType::kU32:
    case shm::ElemType::kI32:
    case shm::ElemType::kU64:
    case shm::ElemType::kI64: {
      const std::uint32_t size = shm::elem_size(f.elem);
      for (std::uint32_t i = 0; i < f.count; ++i) {
        const std::string column = f.count == 1 ? name : name + "_" + std::to_string(i);
        if (f.elem == shm::ElemType::kU64) {
          std::uint64_t x = 0;
          std::memcpy(&x, p + i * size, size);
          v.integer(column, x);
        } else if (f.elem == shm::ElemType::kI64) {
          std::int64_t x = 0;
          std::memcpy(&x, p + i * size, size);
          v.integer(column, x);
        } else if (f.elem == shm::ElemType::kU32) {
          std::uint32_t x = 0;
          std::memcpy(&x, p + i * size, size);
          v.integer(column, x);
        } else {
          std::int32_t x = 0;
          std::memcpy(&x, p + i * size, size);
          v.integer(column, x);
        }
      }
      break;
    }
    case shm::ElemType::kChar:
      v.text(name, std::string(reinterpret_cast<const char*>(p), ::strnlen(reinterpret_cast<const char*>(p), f.size)));
      break;
    default:
      break;
  }
}

/// Visits the extra fields of one record (the raw bytes of a record of that layout).
template <class V>
void visit_extras(const void* record, const std::vector<const shm::FieldInfo*>& extras, V& v) {
  const auto* base = static_cast<const unsigned char*>(record);
  for (const shm::FieldInfo* f : extras) visit_field(base + f->offset, *f, f->name, v);
}

/// Visits every field of a record of `layout` from the layout table alone (reserved and padding
/// fields left out). An array of nested records is visited element by element, each element's
/// columns prefixed "<name>_<i>_" (LinkQuality::rx: rx_0_received, ..., rx_1_window_samples).
template <class V>
void visit_layout(const void* record, const shm::RecordLayout& layout, const std::string& prefix, V& v) {
  const auto* base = static_cast<const unsigned char*>(record);
  for (const shm::FieldInfo& f : layout.fields) {
    const std::string_view name(f.name);
    if (name.rfind("reserved", 0) == 0 || name.rfind("_pad", 0) == 0 || f.elem == shm::ElemType::kU8) continue;
    if (f.elem == shm::ElemType::kStruct) {
      if (f.nested == nullptr) continue;
      for (std::uint32_t i = 0; i < f.count; ++i) {
        visit_layout(base + f.offset + i * f.nested->size, *f.nested, prefix + f.name + "_" + std::to_string(i) + "_",
                     v);
      }
      continue;
    }
    visit_field(base + f.offset, f, prefix + f.name, v);
  }
}

}  // namespace telemandctl::fields
