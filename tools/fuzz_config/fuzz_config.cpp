// libFuzzer target for the strict obms.toml reader (obms::parse_config and
// obms::validate, etc/obms.toml). Oracles (abort on violation):
//  - a rejected file gets code "bad_config" and a message that starts with
//    the file's name (then the key or line:column), never an exception or
//    crash;
//  - an accepted file records its source, and validate() on it either
//    passes or fails the same way (bad_config, naming the file).
#include <cstdint>
#include <string>
#include <string_view>

#include <toml++/toml.h>

#include "obms/config.hpp"
#include "tools/fuzz_common/fuzz_check.hpp"

using fuzz::require;

namespace {
constexpr std::string_view kSource = "fuzz.toml";

bool names_a_token_file(std::string_view text) {
  toml::table root;
  try {
    root = toml::parse(text);
  } catch (const toml::parse_error&) {
    return false;  // parse_config refuses it before reading any file
  }
  for (const char* key : {"control_token_file", "monitor_token_file"}) {
    const toml::node* n = root.at_path(std::string("auth.") + key).node();
    if (n == nullptr) continue;
    const auto* s = n->as_string();
    if (s == nullptr || !s->get().empty()) return true;
  }
  return false;
}

void check_error(const common::Error& e) {
  if (e.code != "bad_config" || !fuzz::names_source(e.message, kSource)) {
    std::fprintf(stderr, "error: %s: %s\n", e.code.c_str(), e.message.c_str());
  }
  require(e.code == "bad_config", "a rejected config has code bad_config");
  require(fuzz::names_source(e.message, kSource), "the error names the file");
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  // [auth] *_token_file makes the reader open the named file; a path such as
  // /dev/stdin would block, and the file system is not what this target is
  // about. Only inputs that name a token file are skipped (the shipped
  // obms.toml sets both to "", which reads nothing), so they are parsed here
  // first when they mention one.
  if (text.find("_file") != std::string_view::npos && names_a_token_file(text)) return 0;
  auto config = obms::parse_config(text, kSource);
  if (!config) {
    check_error(config.error());
    return 0;
  }
  require(config->source == kSource, "an accepted config records its source");
  if (auto v = obms::validate(*config); !v) check_error(v.error());
  return 0;
}
