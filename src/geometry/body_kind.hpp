// The kinds of body a config describes, in one table: a [screw], a [wheel] or an STL [mesh]. The
// name is the config section that gives it and what outputs call it ("kind" in summaries).
#pragma once

#include <array>
#include <optional>
#include <string_view>

namespace helica {

enum class BodyKind { screw, wheel, mesh };

inline constexpr std::array<BodyKind, 3> kBodyKinds = {BodyKind::screw, BodyKind::wheel, BodyKind::mesh};

constexpr const char* body_kind_name(BodyKind kind) {
  switch (kind) {
    case BodyKind::screw: return "screw";
    case BodyKind::wheel: return "wheel";
    case BodyKind::mesh: return "mesh";
  }
  return "?";
}

// The kind a section name stands for, or none.
constexpr std::optional<BodyKind> body_kind_named(std::string_view name) {
  for (BodyKind k : kBodyKinds) {
    if (name == body_kind_name(k)) return k;
  }
  return std::nullopt;
}

}  // namespace helica
