#pragma once
// `obms --check-config FILE` (the unit's ExecStartPre): everything obms would
// refuse at start-up, found without touching the robot or the database, and
// the settings that are valid but dangerous on a real robot, as warnings
// naming the key. docs/deploy.md, "Checking a config".

#include <string>
#include <vector>

#include "common/result.hpp"
#include "obms/config.hpp"

namespace obms {

/// Valid but dangerous on a real robot, one line each, every line naming
/// the key (e.g. "hal.backend = \"sim\": ..."). Empty for a config fit for
/// a robot on a network.
[[nodiscard]] std::vector<std::string> config_warnings(const Config& config);

/// What start-up would check before it opens anything: validate(), the
/// listen verdict, the backend built (the world read and checked, the board
/// tables checked; no device opened), each board's device node and I2C bus
/// present, the database's directory present, model.dir a directory when it
/// exists. The token, TLS and password files were read by load_config. The
/// error names the file and the key.
[[nodiscard]] common::Result<void> check_startup(const Config& config);

}  // namespace obms
