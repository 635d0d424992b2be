// Enum <-> string, one table per enum.
//
// Each enum has an invalid sentinel first (an unknown string maps to it, never
// silently to a real value) and a specialisation of EnumNames beside its
// declaration listing every valid value with its name:
//
//   template <> struct EnumNames<AntiWindup> {
//     static constexpr std::array<std::pair<AntiWindup, const char*>, 3> kEntries = {{...}};
//   };
//
// The configuration parser, the schema and docs generator and every output
// writer go through enum_name / enum_from_name / enum_names.
#pragma once

#include <string>
#include <vector>

namespace ddtune {

template <typename E>
struct EnumNames;  // specialise with kEntries

/// The name of `e`, "invalid" for the sentinel or a value not in the table.
template <typename E>
const char* enum_name(E e) {
  for (const auto& [v, n] : EnumNames<E>::kEntries)
    if (v == e) return n;
  return "invalid";
}

/// The value named `name`, E::kInvalid if none is.
template <typename E>
E enum_from_name(const std::string& name) {
  for (const auto& [v, n] : EnumNames<E>::kEntries)
    if (name == n) return v;
  return E::kInvalid;
}

/// Every valid name, in table order.
template <typename E>
std::vector<std::string> enum_names() {
  std::vector<std::string> out;
  for (const auto& entry : EnumNames<E>::kEntries) out.emplace_back(entry.second);
  return out;
}

}  // namespace ddtune
