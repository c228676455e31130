// Fuzz harness: a config's text through the readers `helica info` runs (TOML, [medium],
// [container], [bed], [[bodies]] with generated meshes, [vehicle] with its motors).
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.hpp"
#include "dem/setup.hpp"
#include "io/config.hpp"
#include "io/config_sections.hpp"
#include "mbd/vehicle_spec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const helica::ConfigDocument doc = helica::ConfigDocument::from_string(text, "fuzz.toml");
    helica::DemSetup setup = helica::read_dem_setup(doc);
    if (auto vt = doc.root().table("vehicle")) helica::read_craft(*vt, setup);
    helica::check_top_level(doc.root());
  } catch (const helica::Error&) {
    // refused with a message: what bad input should get
  }
  return 0;
}
