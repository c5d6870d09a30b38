#pragma once
// The run log's entries: fixed-size records, so that the control loop logs without allocating
// (STYLE.md, the real-time loop). Their texts are kept inline; a detail is written in place as
// JSON (DetailWriter), byte for byte what nlohmann::json's dump() gives for the same object.

#include <cstddef>
#include <cstdint>
#include <ostream>
#include <string>
#include <string_view>

namespace gannet::runtime {

/// Text of at most N − 1 bytes kept inline (NUL-terminated). Longer text is cut, visibly: it
/// ends in "..." and truncated() is true. Reads, compares and prints as a std::string_view.
template <std::size_t N>
class LogText {
  static_assert(N > 4 && N <= 65535);

 public:
  static constexpr std::size_t kCapacity = N - 1;
  LogText() noexcept = default;
  // Implicit: entries are written from literals, ids and names.
  LogText(std::string_view text) noexcept { assign(text); }  // NOLINT(google-explicit-constructor)
  LogText(const char* text) noexcept : LogText(std::string_view(text)) {}  // NOLINT(google-explicit-constructor)
  LogText(const std::string& text) noexcept : LogText(std::string_view(text)) {}  // NOLINT(google-explicit-constructor)

  void assign(std::string_view text) noexcept {
    truncated_ = text.size() > kCapacity;
    const std::size_t n = truncated_ ? kCapacity : text.size();
    text.copy(data_, n);
    if (truncated_) data_[n - 3] = data_[n - 2] = data_[n - 1] = '.';
    set_size(n);
  }
  [[nodiscard]] std::string_view view() const noexcept { return {data_, size_}; }
  operator std::string_view() const noexcept { return view(); }  // NOLINT(google-explicit-constructor)
  [[nodiscard]] const char* c_str() const noexcept { return data_; }
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  [[nodiscard]] bool empty() const noexcept { return size_ == 0; }
  [[nodiscard]] bool truncated() const noexcept { return truncated_; }
  [[nodiscard]] std::size_t find(std::string_view what, std::size_t from = 0) const noexcept { return view().find(what, from); }
  [[nodiscard]] const char* begin() const noexcept { return data_; }  ///< as a container (json::parse takes it)
  [[nodiscard]] const char* end() const noexcept { return data_ + size_; }
  /// A copy as a std::string (allocates: for the writer's side, not the loop).
  [[nodiscard]] std::string str() const { return std::string(view()); }

  /// For writers that format in place (snprintf, DetailWriter): the buffer of kCapacity + 1
  /// bytes, then the length written.
  [[nodiscard]] char* buffer() noexcept { return data_; }
  void set_size(std::size_t n, bool truncated = false) noexcept {
    size_ = static_cast<std::uint16_t>(n < kCapacity ? n : kCapacity);
    data_[size_] = '\0';
    truncated_ = truncated_ || truncated;
  }

  friend bool operator==(const LogText& a, std::string_view b) noexcept { return a.view() == b; }
  friend std::ostream& operator<<(std::ostream& o, const LogText& t) { return o << t.view(); }

 private:
  std::uint16_t size_ = 0;
  bool truncated_ = false;
  char data_[N] = {};
};

/// Capacities of a log entry's texts (with their terminating NUL): a step id has at most 64
/// characters (plans.md), a transition or event name is one with a prefix and a suffix. A
/// detail longer than its capacity is cut after its last whole value and marked
/// "truncated": true (DetailWriter).
inline constexpr std::size_t kLogKindSize = 16;
inline constexpr std::size_t kLogNameSize = 128;
inline constexpr std::size_t kLogStepSize = 72;
inline constexpr std::size_t kLogDetailSize = 2048;

/// One entry of the run's event log (firings and events, in order). Fixed-size: logging one
/// copies it into storage the runner reserved.
struct LogEntry {
  std::uint64_t seq = 0;
  double t_s = 0;
  LogText<kLogKindSize> kind;  ///< "fired" (a transition), "event" (posted to the net), "dropped" (not used), ...
  LogText<kLogNameSize> name;  ///< transition id or event name
  LogText<kLogStepSize> step;  ///< step id, if any
  LogText<kLogDetailSize> detail = "{}";  ///< JSON object: why (a failure's reason, a limit's figures)
};

/// Writes a JSON object into a fixed buffer without allocating, formatted as nlohmann::json's
/// dump() formats it: no spaces, strings escaped as it escapes them, doubles as it prints them
/// (its own shortest-digits formatter: "1.0" for integral values, non-finite as null). Members come in the
/// order written: write them in nlohmann's (sorted by key) to get its text. When the object
/// does not fit, it is cut after the last value that did and ends with "truncated": true.
///   DetailWriter w(entry.detail);
///   w.field("from", name);
///   w.finish();
class DetailWriter {
 public:
  template <std::size_t N>
  explicit DetailWriter(LogText<N>& out) noexcept : DetailWriter(out.buffer(), N) {
    target_ = &out;
    set_size_ = [](void* t, std::size_t n, bool cut) noexcept { static_cast<LogText<N>*>(t)->set_size(n, cut); };
  }
  /// Into `size` bytes at `buf` (NUL-terminated at finish()).
  DetailWriter(char* buf, std::size_t size) noexcept;

  void field(std::string_view key, std::string_view value) noexcept;
  void field(std::string_view key, const char* value) noexcept { field(key, std::string_view(value)); }
  void field(std::string_view key, double value) noexcept;
  void field(std::string_view key, std::int64_t value) noexcept;
  void field(std::string_view key, std::uint64_t value) noexcept;
  void field(std::string_view key, std::uint32_t value) noexcept { field(key, static_cast<std::uint64_t>(value)); }
  void field(std::string_view key, int value) noexcept { field(key, static_cast<std::int64_t>(value)); }
  void field(std::string_view key, bool value) noexcept;
  void null_field(std::string_view key) noexcept;
  /// A member holding an array / an object (key empty: an element of the enclosing array).
  void begin_array(std::string_view key) noexcept;
  void end_array() noexcept;
  void begin_object(std::string_view key = {}) noexcept;
  void end_object() noexcept;
  /// Closes the object (and anything left open); the text is complete. Returns its length.
  std::size_t finish() noexcept;
  /// Whether the object was cut to fit.
  [[nodiscard]] bool cut() const noexcept { return cut_; }

 private:
  static constexpr int kMaxDepth = 8;
  /// Room kept at the end for closing what is open and the truncation mark.
  static constexpr std::size_t kTail = kMaxDepth + sizeof(",\"truncated\":true");
  void open(char c) noexcept;
  void close() noexcept;
  bool key(std::string_view k) noexcept;  ///< the separator and "k": (false: no room)
  bool put(std::string_view text) noexcept;
  bool put_escaped(std::string_view text) noexcept;
  void value_done() noexcept;  ///< a complete value: where a cut may fall

  char* buf_;
  std::size_t cap_;
  void* target_ = nullptr;
  void (*set_size_)(void*, std::size_t, bool) noexcept = nullptr;
  std::size_t n_ = 0;
  int depth_ = 0;
  char closer_[kMaxDepth] = {};
  bool first_[kMaxDepth] = {};
  bool cut_ = false;
  struct Mark {
    std::size_t n = 0;
    int depth = 0;
    bool first[kMaxDepth] = {};
  } mark_;
  bool finished_ = false;
};

}  // namespace gannet::runtime
