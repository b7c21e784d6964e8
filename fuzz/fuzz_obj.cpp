// libFuzzer target: the obj reader (see fuzz_readers.h for what is checked).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "fuzz_readers.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  svkit::fuzz::run_reader("obj", std::string_view(reinterpret_cast<const char*>(data), size));
  return 0;
}
