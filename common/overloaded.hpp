#pragma once
// The usual std::visit helper: one callable made of several lambdas, one per
// alternative of a variant.
//   std::visit(common::Overloaded{[](const A&) {...}, [](const B&) {...}}, v);

namespace common {

template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};
template <class... F>
Overloaded(F...) -> Overloaded<F...>;

}  // namespace common
