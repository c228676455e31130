// Fuzz harness: an MJCF (or URDF) model's text through Helica's loader up to MuJoCo's parser and
// compiler, as a [vehicle] mjcf file takes it.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.hpp"
#include "mbd/mujoco_system.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string xml(reinterpret_cast<const char*>(data), size);
  try {
    helica::MujocoSystem::from_xml(xml, "fuzz.xml");
  } catch (const helica::Error&) {
  }
  return 0;
}
