#pragma once
// What the Recording (obms/control/recording.hpp) may see of the control
// thread: the learner, read only, and the time. It changes nothing through
// it; what it needs done (stop a robot whose record failed, enter a replay)
// it returns as a typed effect or leaves to the Supervisor, the owner of
// modes and wheels.

#include "common/clock.hpp"

namespace obms {

class Learner;

struct ControlView {
  const Learner& learner;  ///< the network in force (copied for a session's start)
  common::Duration now;    ///< [ns] control-clock time of the call
};

/// What a tick's store health check found (Recording::on_tick).
enum class StoreHealthChange : unsigned char {
  none,       ///< as before
  failed,     ///< writing stopped: a moving robot must stop (PROTOCOL.md 11.3)
  recovered,  ///< writing works again
};

}  // namespace obms
