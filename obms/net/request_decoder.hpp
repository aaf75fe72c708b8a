#pragma once
// The io thread's half of a request: JSON in, a typed Command out
// (obms/control/commands.hpp), or an error naming the bad field. Everything
// that can be checked without the daemon's state is checked here, so the
// control thread never parses JSON and never sees a malformed request.

#include <string>

#include "common/result.hpp"
#include "obms/control/commands.hpp"
#include "proto/codec.hpp"

namespace obms {

/// What the decoder knows about the sender.
struct DecodeContext {
  std::string client_name;  ///< the name it gave in hello (session_start's default operator)
};

/// Decodes one request line's body (`type` is its request type) into a
/// Command. Errors carry PROTOCOL.md's codes (bad_field, missing_field,
/// unknown_type) and name the field.
[[nodiscard]] common::Result<Command> decode_command(std::string_view type, const proto::Json& body,
                                                     const DecodeContext& context);

/// Model file names: a file inside [model] dir, nothing that walks out of it
/// (letters, digits, '.', '_', '-', not starting with '.', at most 128 bytes).
[[nodiscard]] bool valid_model_name(std::string_view name) noexcept;

}  // namespace obms
