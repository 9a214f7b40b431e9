// Fuzz target: the protocol parser. Any byte string is either a protocol or refused with an
// InputError (JSON path and value); nothing else may escape, crash or trip a sanitizer.
#include <cstddef>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "gdem/protocol/protocol.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(data, data + size);
  } catch (const nlohmann::json::exception&) {
    return 0;  // not JSON: read_json_file turns this into an InputError
  }
  try {
    (void)gdem::protocol::parse_protocol(j, "/nonexistent/base", "/nonexistent/out/run");
  } catch (const gdem::io::InputError&) {
  }
  return 0;
}
