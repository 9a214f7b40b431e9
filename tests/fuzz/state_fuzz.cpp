// Fuzz target: the state readers, gdem's JSON state and LAMMPS data files, dispatched on the
// first character as read_state does. Accepted or refused with an InputError, nothing else.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "gdem/protocol/lammps_data.hpp"
#include "gdem/protocol/state_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    if (text.find_first_not_of(" \t\r\n") != std::string::npos &&
        text[text.find_first_not_of(" \t\r\n")] == '{') {
      nlohmann::json j;
      try {
        j = nlohmann::json::parse(text);
      } catch (const nlohmann::json::exception&) {
        return 0;
      }
      (void)gdem::protocol::state_from_json(j, "fuzz:$");
    } else {
      std::istringstream in(text);
      (void)gdem::protocol::parse_lammps_data(in, "fuzz.data");
    }
  } catch (const gdem::io::InputError&) {
  }
  return 0;
}
