#pragma once
// Selects a learn::Kernel for one scope and restores the previous one, so a
// test that pins the specification's bits runs the scalar path whatever the
// process default (learn/README.md, "The vectorised kernel").

#include "learn/kernel.hpp"

namespace kernel_guard {

class Use {
 public:
  explicit Use(learn::Kernel kernel) : previous_(learn::kernel()), got_(learn::set_kernel(kernel)) {}
  ~Use() { learn::set_kernel(previous_); }
  Use(const Use&) = delete;
  Use& operator=(const Use&) = delete;
  /// The kernel actually selected (scalar when the CPU has no AVX2/FMA).
  learn::Kernel got() const noexcept { return got_; }

 private:
  learn::Kernel previous_;
  learn::Kernel got_;
};

}  // namespace kernel_guard
