#pragma once
// Errors at boundaries are values (STYLE.md): a Result carries either a value
// or an Error with a stable machine-readable code and a message a person can
// act on. Exceptions stop in main().

#include <cassert>
#include <string>
#include <utility>
#include <variant>

namespace common {

/// What went wrong: `code` is stable (tests and clients match on it),
/// `message` names the file, field or device and says what to do.
struct Error {
  std::string code;     ///< e.g. "bad_world", "io", "corrupt_model"
  std::string message;  ///< one human-readable line
};

/// Either a T or an Error. Modelled on std::expected (C++23).
template <class T>
class [[nodiscard]] Result {
 public:
  Result(T value) : v_(std::move(value)) {}            // NOLINT: implicit by design
  Result(Error error) : v_(std::move(error)) {}        // NOLINT: implicit by design

  /// True when a value is held.
  [[nodiscard]] bool ok() const noexcept { return v_.index() == 0; }
  explicit operator bool() const noexcept { return ok(); }

  /// The value; only valid when ok().
  T& value() & { assert(ok()); return std::get<0>(v_); }
  const T& value() const& { assert(ok()); return std::get<0>(v_); }
  T&& value() && { assert(ok()); return std::get<0>(std::move(v_)); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }

  /// The error; only valid when !ok().
  const Error& error() const& { assert(!ok()); return std::get<1>(v_); }
  Error&& error() && { assert(!ok()); return std::get<1>(std::move(v_)); }

 private:
  std::variant<T, Error> v_;
};

/// Result of an operation that returns nothing on success.
template <>
class [[nodiscard]] Result<void> {
 public:
  Result() = default;
  Result(Error error) : error_(std::move(error)), failed_(true) {}  // NOLINT

  [[nodiscard]] bool ok() const noexcept { return !failed_; }
  explicit operator bool() const noexcept { return ok(); }
  const Error& error() const& { assert(failed_); return error_; }
  Error&& error() && { assert(failed_); return std::move(error_); }

 private:
  Error error_;
  bool failed_ = false;
};

// Early return of a failed Result's error from the enclosing function, which
// must return a Result too:
//   COMMON_TRY(check(x));              // a Result<void> (or any Result) step
//   COMMON_TRY_VAR(n, parse(text));    // declares `n`, the Result; use *n after
// COMMON_TRY's temporary gets a unique name (__COUNTER__), so a lambda using
// it inside another COMMON_TRY does not shadow (-Wshadow).
#define COMMON_TRY_CONCAT_(a, b) a##b
#define COMMON_TRY_NAME_(n) COMMON_TRY_CONCAT_(common_try_, n)
#define COMMON_TRY_IMPL_(name, expr)                                  \
  do {                                                                \
    if (auto name = (expr); !name) return std::move(name).error();    \
  } while (false)
#define COMMON_TRY(expr) COMMON_TRY_IMPL_(COMMON_TRY_NAME_(__COUNTER__), expr)
#define COMMON_TRY_VAR(var, expr) \
  auto var = (expr);              \
  if (!var) return std::move(var).error()

/// Shorthand for building an Error result: `return fail("io", "cannot open " + p);`
inline Error fail(std::string code, std::string message) {
  return Error{std::move(code), std::move(message)};
}

}  // namespace common
