#include "gannet/engine/analyser.hpp"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cstring>
#include <limits>
#include <new>
#include <utility>

#include <sys/mman.h>

namespace gannet::engine {

// 128-bit intermediates for exact overflow checks (GCC/Clang extension).
__extension__ using Int128 = __int128;
__extension__ using UInt128 = unsigned __int128;

namespace {

constexpr std::uint32_t kNoState = std::numeric_limits<std::uint32_t>::max();

std::uint32_t bits_for(Tokens v) { return v == 0 ? 0 : static_cast<std::uint32_t>(std::bit_width(v)); }

/// Per-place bit fields of a packed marking, held in 64-bit words while it is worked on and
/// stored as its first stride() bytes. No field straddles a word, so reading or writing one
/// is a single aligned word operation (and store-to-load forwarding works when a successor
/// is built right after copying its parent).
class Layout {
 public:
  explicit Layout(std::vector<std::uint32_t> widths) : width_(std::move(widths)) { place_fields(); }

  [[nodiscard]] std::uint32_t bits() const noexcept { return bits_; }
  [[nodiscard]] std::uint32_t stride() const noexcept { return stride_; }
  [[nodiscard]] std::uint32_t words() const noexcept { return words_; }
  [[nodiscard]] std::size_t places() const noexcept { return width_.size(); }
  [[nodiscard]] Tokens max_value(PlaceId p) const noexcept {
    return width_[p] >= 64 ? std::numeric_limits<Tokens>::max() : (Tokens{1} << width_[p]) - 1;
  }

  [[nodiscard]] Tokens get(const std::uint64_t* s, PlaceId p) const noexcept {
    const std::uint32_t w = width_[p];
    if (w == 0) return 0;
    const std::uint64_t v = s[offset_[p] >> 6] >> (offset_[p] & 63);
    return w >= 64 ? v : v & ((std::uint64_t{1} << w) - 1);
  }
  void set(std::uint64_t* s, PlaceId p, Tokens v) const noexcept {
    const std::uint32_t w = width_[p];
    if (w == 0) return;
    const std::uint32_t sh = offset_[p] & 63;
    const std::uint64_t mask = w >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << w) - 1;
    std::uint64_t& word = s[offset_[p] >> 6];
    word = (word & ~(mask << sh)) | ((v & mask) << sh);
  }
  void encode(std::span<const Tokens> m, std::uint64_t* s) const noexcept {
    std::fill(s, s + words_, std::uint64_t{0});
    for (PlaceId p = 0; p < m.size(); ++p) set(s, p, m[p]);
  }
  void decode(const std::uint64_t* s, std::span<Tokens> m) const noexcept {
    for (PlaceId p = 0; p < m.size(); ++p) m[p] = get(s, p);
  }

  void widen(PlaceId p, Tokens needed) {
    width_[p] = std::min<std::uint32_t>(64, std::max(bits_for(needed), std::max<std::uint32_t>(2 * width_[p], 8)));
    place_fields();
  }

 private:
  void place_fields() {
    offset_.resize(width_.size());
    std::uint32_t off = 0;
    for (std::size_t p = 0; p < width_.size(); ++p) {
      if ((off & 63) + width_[p] > 64) off = (off + 63) & ~63u;  // start a new word
      offset_[p] = off;
      off += width_[p];
    }
    bits_ = off;
    stride_ = std::max<std::uint32_t>(1, (off + 7) / 8);
    words_ = (stride_ + 7) / 8;
  }
  std::vector<std::uint32_t> width_;
  std::vector<std::uint32_t> offset_;
  std::uint32_t bits_ = 0;
  std::uint32_t stride_ = 1;
  std::uint32_t words_ = 1;
};

std::uint64_t hash_words(const std::uint64_t* s, std::uint32_t words) noexcept {
  std::uint64_t h = 0x9E3779B97F4A7C15ull;
  for (std::uint32_t i = 0; i < words; ++i) {
    h = (h ^ s[i]) * 0xBF58476D1CE4E5B9ull;
    h ^= h >> 31;
  }
  h ^= h >> 33;
  h *= 0xFF51AFD7ED558CCDull;
  h ^= h >> 33;
  return h;
}

/// Zero-initialised anonymous memory that grows without copying (mremap) and asks for
/// transparent huge pages: the state store and hash table are probed at random, and on 4 KiB
/// pages nearly every probe would also miss the TLB.
class Region {
 public:
  Region() = default;
  Region(const Region&) = delete;
  Region& operator=(const Region&) = delete;
  Region(Region&& o) noexcept : base_(std::exchange(o.base_, nullptr)), bytes_(std::exchange(o.bytes_, 0)) {}
  Region& operator=(Region&& o) noexcept {
    if (this != &o) {
      release();
      base_ = std::exchange(o.base_, nullptr);
      bytes_ = std::exchange(o.bytes_, 0);
    }
    return *this;
  }
  ~Region() { release(); }

  /// Makes at least `bytes` bytes addressable, keeping the contents; new bytes are zero.
  void reserve(std::size_t bytes) {
    if (bytes <= bytes_) return;
    const std::size_t want = round_up(std::max(bytes, bytes_ * 2));
    void* p = base_ == nullptr ? ::mmap(nullptr, want, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0)
                               : ::mremap(base_, bytes_, want, MREMAP_MAYMOVE);
    if (p == MAP_FAILED) throw std::bad_alloc();
    ::madvise(p, want, MADV_HUGEPAGE);  // best effort: ignored where THP is off
    base_ = static_cast<std::uint8_t*>(p);
    bytes_ = want;
  }
  [[nodiscard]] std::uint8_t* data() const noexcept { return base_; }
  [[nodiscard]] std::size_t capacity() const noexcept { return bytes_; }

 private:
  static std::size_t round_up(std::size_t n) {
    constexpr std::size_t kHuge = std::size_t{2} << 20;
    return n < kHuge ? ((n + 4095) / 4096) * 4096 : ((n + kHuge - 1) / kHuge) * kHuge;
  }
  void release() noexcept {
    if (base_ != nullptr) ::munmap(base_, bytes_);
    base_ = nullptr;
    bytes_ = 0;
  }
  std::uint8_t* base_ = nullptr;
  std::size_t bytes_ = 0;
};

/// An append-only array of trivially copyable values in a Region.
template <typename T>
class Column {
 public:
  void push_back(T v) {
    if (size_ == cap_) {
      region_.reserve((size_ + 1) * sizeof(T));
      cap_ = region_.capacity() / sizeof(T);
    }
    data()[size_++] = v;
  }
  [[nodiscard]] T* data() const noexcept { return reinterpret_cast<T*>(region_.data()); }
  [[nodiscard]] std::size_t size() const noexcept { return size_; }
  [[nodiscard]] std::size_t bytes() const noexcept { return region_.capacity(); }
  T& operator[](std::size_t i) noexcept { return data()[i]; }
  const T& operator[](std::size_t i) const noexcept { return data()[i]; }

 private:
  Region region_;
  std::size_t size_ = 0;
  std::size_t cap_ = 0;
};

/// Packed markings in one array, indexed by state number, plus an open-addressing set of
/// state numbers. A slot holds (hash tag << 32) | (state + 1), 0 when empty, where the tag is
/// the hash's top 32 bits and also gives the home slot (its top log2(slots) bits): growing
/// the table re-places slots from their tags alone, without touching the markings.
class StateStore {
 public:
  explicit StateStore(Layout layout) : layout_(std::move(layout)) {
    data_.reserve(kTail + 4096);
    new_table(12);
    tail_mask();
  }

  [[nodiscard]] const Layout& layout() const noexcept { return layout_; }
  [[nodiscard]] std::uint64_t size() const noexcept { return count_; }

  /// Copies state i into layout().words() words (bytes past the stride read as zero).
  void load(std::uint64_t i, std::uint64_t* out) const noexcept {
    const std::uint8_t* p = data_.data() + i * layout_.stride();
    const std::uint32_t n = layout_.words();
    for (std::uint32_t k = 0; k < n; ++k) std::memcpy(&out[k], p + 8 * k, 8);  // tail padding keeps this in bounds
    out[n - 1] &= last_mask_;
  }
  void decode(std::uint64_t i, std::span<Tokens> m) const noexcept {
    std::uint64_t w[kMaxStackWords];
    if (layout_.words() <= kMaxStackWords) {
      load(i, w);
      layout_.decode(w, m);
    } else {
      std::vector<std::uint64_t> big(layout_.words());
      load(i, big.data());
      layout_.decode(big.data(), m);
    }
  }

  [[nodiscard]] std::uint64_t hash(const std::uint64_t* words) const noexcept {
    return hash_words(words, layout_.words());
  }

  void prefetch(std::uint64_t h) const noexcept { __builtin_prefetch(&slots()[home(h >> 32)]); }
  /// Prefetches the stored marking of the first slot whose tag matches (a likely duplicate).
  void prefetch_candidate(std::uint64_t h) const noexcept {
    const std::uint64_t tag = h >> 32;
    const std::uint64_t* s = slots();
    for (std::uint64_t pos = home(tag);; pos = (pos + 1) & mask_) {
      const std::uint64_t slot = s[pos];
      if (slot == 0) return;
      if ((slot >> 32) == tag) {
        __builtin_prefetch(data_.data() + ((slot & 0xFFFFFFFFull) - 1) * layout_.stride());
        return;
      }
    }
  }

  /// The index of a stored marking, or kNoState.
  [[nodiscard]] std::uint32_t find(const std::uint64_t* words, std::uint64_t h) const noexcept {
    const std::uint64_t tag = h >> 32;
    const std::uint64_t* s = slots();
    for (std::uint64_t pos = home(tag);; pos = (pos + 1) & mask_) {
      const std::uint64_t slot = s[pos];
      if (slot == 0) return kNoState;
      if ((slot >> 32) == tag) {
        const auto idx = static_cast<std::uint32_t>((slot & 0xFFFFFFFFull) - 1);
        if (equal(idx, words)) return idx;
      }
    }
  }

  /// Returns {state index, inserted}.
  std::pair<std::uint32_t, bool> insert(const std::uint64_t* words, std::uint64_t h) {
    const std::uint64_t tag = h >> 32;
    std::uint64_t* s = slots();
    std::uint64_t pos = home(tag);
    while (true) {
      const std::uint64_t slot = s[pos];
      if (slot == 0) break;
      if ((slot >> 32) == tag) {
        const auto idx = static_cast<std::uint32_t>((slot & 0xFFFFFFFFull) - 1);
        if (equal(idx, words)) return {idx, false};
      }
      pos = (pos + 1) & mask_;
    }
    const auto idx = static_cast<std::uint32_t>(count_);
    s[pos] = (tag << 32) | (static_cast<std::uint64_t>(idx) + 1);
    const std::uint32_t stride = layout_.stride();
    data_.reserve((count_ + 1) * stride + kTail);
    std::memcpy(data_.data() + count_ * stride, words, stride);
    ++count_;
    if (count_ * 10 > (mask_ + 1) * 7 && table_bits_ < 32) grow_table();
    return {idx, true};
  }

  /// Re-encodes every stored marking with a new layout (a place needed more bits).
  void relayout(Layout next) {
    std::vector<Tokens> m(layout_.places());
    std::vector<std::uint64_t> buf(next.words());
    Region fresh;
    fresh.reserve(count_ * next.stride() + kTail);
    for (std::uint64_t i = 0; i < count_; ++i) {
      decode(i, m);
      next.encode(m, buf.data());
      std::memcpy(fresh.data() + i * next.stride(), buf.data(), next.stride());
    }
    layout_ = std::move(next);
    tail_mask();
    data_ = std::move(fresh);
    // Hashes changed with the encoding: rebuild the table from the markings.
    new_table(table_bits_);
    for (std::uint64_t i = 0; i < count_; ++i) {
      load(i, buf.data());
      place((hash(buf.data()) >> 32) << 32 | (i + 1));
    }
  }

  [[nodiscard]] std::uint64_t bytes() const noexcept {
    return count_ * layout_.stride() + (mask_ + 1) * sizeof(std::uint64_t);
  }

 private:
  static constexpr std::size_t kTail = 16;  // readable padding after the last state
  static constexpr std::uint32_t kMaxStackWords = 64;

  void tail_mask() noexcept {
    const std::uint32_t rem = layout_.stride() % 8;
    last_mask_ = rem == 0 ? ~std::uint64_t{0} : (std::uint64_t{1} << (8 * rem)) - 1;
  }
  [[nodiscard]] bool equal(std::uint32_t idx, const std::uint64_t* words) const noexcept {
    const std::uint8_t* p = data_.data() + std::uint64_t{idx} * layout_.stride();
    const std::uint32_t n = layout_.words();
    std::uint64_t diff = 0;
    for (std::uint32_t k = 0; k + 1 < n; ++k) {
      std::uint64_t w;
      std::memcpy(&w, p + 8 * k, 8);
      diff |= w ^ words[k];
    }
    std::uint64_t w;
    std::memcpy(&w, p + 8 * (n - 1), 8);
    diff |= (w & last_mask_) ^ words[n - 1];
    return diff == 0;
  }
  [[nodiscard]] std::uint64_t* slots() const noexcept { return reinterpret_cast<std::uint64_t*>(table_.data()); }
  [[nodiscard]] std::uint64_t home(std::uint64_t tag) const noexcept { return tag >> (32 - table_bits_); }

  void new_table(std::uint32_t bits) {
    table_ = Region();
    table_bits_ = bits;
    mask_ = (std::uint64_t{1} << bits) - 1;
    table_.reserve((mask_ + 1) * sizeof(std::uint64_t));
  }
  void place(std::uint64_t slot) noexcept {
    std::uint64_t* s = slots();
    std::uint64_t pos = home(slot >> 32);
    while (s[pos] != 0) pos = (pos + 1) & mask_;
    s[pos] = slot;
  }
  void grow_table() {
    Region old = std::move(table_);
    const std::uint64_t old_slots = mask_ + 1;
    new_table(table_bits_ + 1);
    const auto* o = reinterpret_cast<const std::uint64_t*>(old.data());
    for (std::uint64_t i = 0; i < old_slots; ++i)
      if (o[i] != 0) place(o[i]);
  }

  Layout layout_;
  Region data_;
  Region table_;
  std::uint32_t table_bits_ = 0;
  std::uint64_t mask_ = 0;
  std::uint64_t count_ = 0;
  std::uint64_t last_mask_ = ~std::uint64_t{0};
};

/// Net in flat arrays for fast enabling checks during exploration.
struct FlatNet {
  struct Change {
    PlaceId place;
    bool increase;
    Tokens amount;
  };
  struct T {
    std::uint32_t in_b, in_e, rd_b, rd_e, inh_b, inh_e, ch_b, ch_e;
    std::int32_t priority;
    bool unconditional;
    Int128 sum_delta;
  };
  std::vector<T> t;
  std::vector<Arc> arcs;
  std::vector<Change> changes;
  std::vector<std::vector<TransitionId>> triggered_by;  // place -> transitions needing tokens there
  std::vector<TransitionId> always_candidates;          // transitions needing no tokens
  std::vector<bool> inhibited;                          // place -> some transition has an inhibitor arc on it
  std::vector<std::vector<TransitionId>> producers;     // place -> transitions that add tokens to it
  // For the stubborn sets: place -> transitions that take tokens from it (net), that need
  // tokens there (input or read arc), that have an inhibitor arc on it.
  std::vector<std::vector<TransitionId>> decreasers, needers, inhibitor_holders;
  bool has_reads = false;
  bool has_inhibitors = false;
  // place -> highest priority of an unconditional transition with an input or read arc on it
  std::vector<std::int32_t> preemptor_priority;
  bool use_triggers = false;
  bool has_priorities = false;

  explicit FlatNet(const Net& net) {
    const std::size_t nt = net.transition_count();
    t.resize(nt);
    triggered_by.resize(net.place_count());
    inhibited.assign(net.place_count(), false);
    producers.resize(net.place_count());
    decreasers.resize(net.place_count());
    needers.resize(net.place_count());
    inhibitor_holders.resize(net.place_count());
    preemptor_priority.assign(net.place_count(), std::numeric_limits<std::int32_t>::min());
    const std::int32_t p0 = nt > 0 ? net.transition(0).priority : 0;
    for (TransitionId i = 0; i < nt; ++i) {
      const Transition& tr = net.transition(i);
      T& f = t[i];
      auto push = [&](const std::vector<Arc>& a, std::uint32_t& b, std::uint32_t& e) {
        b = static_cast<std::uint32_t>(arcs.size());
        arcs.insert(arcs.end(), a.begin(), a.end());
        e = static_cast<std::uint32_t>(arcs.size());
      };
      push(tr.inputs, f.in_b, f.in_e);
      push(tr.reads, f.rd_b, f.rd_e);
      push(tr.inhibitors, f.inh_b, f.inh_e);
      f.priority = tr.priority;
      f.unconditional = tr.unconditional();
      has_priorities |= tr.priority != p0;
      for (const Arc& a : tr.inhibitors) inhibited[a.place] = true;
      has_reads |= !tr.reads.empty();
      has_inhibitors |= !tr.inhibitors.empty();
      for (const Arc& a : tr.inputs) needers[a.place].push_back(i);
      for (const Arc& a : tr.reads) needers[a.place].push_back(i);
      for (const Arc& a : tr.inhibitors) inhibitor_holders[a.place].push_back(i);
      if (tr.unconditional()) {
        for (const Arc& a : tr.inputs) preemptor_priority[a.place] = std::max(preemptor_priority[a.place], tr.priority);
        for (const Arc& a : tr.reads) preemptor_priority[a.place] = std::max(preemptor_priority[a.place], tr.priority);
      }
      // Net change per place (inputs and outputs are merged per place by NetBuilder).
      f.ch_b = static_cast<std::uint32_t>(changes.size());
      f.sum_delta = 0;
      std::vector<std::pair<PlaceId, Int128>> d;
      for (const Arc& a : tr.inputs) d.emplace_back(a.place, -static_cast<Int128>(a.weight));
      for (const Arc& a : tr.outputs) d.emplace_back(a.place, static_cast<Int128>(a.weight));
      std::sort(d.begin(), d.end());
      for (std::size_t k = 0; k < d.size();) {
        const PlaceId p = d[k].first;
        Int128 s = 0;
        for (; k < d.size() && d[k].first == p; ++k) s += d[k].second;
        if (s == 0) continue;
        f.sum_delta += s;
        changes.push_back({p, s > 0, static_cast<Tokens>(s > 0 ? s : -s)});
      }
      f.ch_e = static_cast<std::uint32_t>(changes.size());
      for (std::uint32_t k = f.ch_b; k < f.ch_e; ++k)
        (changes[k].increase ? producers : decreasers)[changes[k].place].push_back(i);
      // Trigger: one place whose emptiness disables t (the first input or read arc).
      if (!tr.inputs.empty())
        triggered_by[tr.inputs.front().place].push_back(i);
      else if (!tr.reads.empty())
        triggered_by[tr.reads.front().place].push_back(i);
      else
        always_candidates.push_back(i);
    }
    use_triggers = nt > 64;
  }

  [[nodiscard]] bool enabled(TransitionId i, const Tokens* m) const noexcept {
    const T& f = t[i];
    for (std::uint32_t k = f.in_b; k < f.in_e; ++k)
      if (m[arcs[k].place] < arcs[k].weight) return false;
    for (std::uint32_t k = f.rd_b; k < f.rd_e; ++k)
      if (m[arcs[k].place] < arcs[k].weight) return false;
    for (std::uint32_t k = f.inh_b; k < f.inh_e; ++k)
      if (m[arcs[k].place] >= arcs[k].weight) return false;
    return true;
  }

  /// Transitions that may fire in marking m (see analyse()), ascending ids.
  void firable(const Tokens* m, std::size_t places, std::vector<TransitionId>& out) const {
    out.clear();
    if (!use_triggers) {
      for (TransitionId i = 0; i < t.size(); ++i)
        if (enabled(i, m)) out.push_back(i);
    } else {
      for (TransitionId i : always_candidates)
        if (enabled(i, m)) out.push_back(i);
      for (PlaceId p = 0; p < places; ++p) {
        if (m[p] == 0) continue;
        for (TransitionId i : triggered_by[p])
          if (enabled(i, m)) out.push_back(i);
      }
      std::sort(out.begin(), out.end());
    }
    if (has_priorities && !out.empty()) {
      std::int32_t bar = std::numeric_limits<std::int32_t>::min();
      for (TransitionId i : out)
        if (t[i].unconditional) bar = std::max(bar, t[i].priority);
      std::erase_if(out, [&](TransitionId i) { return t[i].priority < bar; });
    }
  }
};


/// Stubborn-set reduction of `firable` (analyser.hpp): enabled transitions of a closure.
class Stubborn {
 public:
  explicit Stubborn(const FlatNet& f) : f_(f), in_set_(f.t.size(), 0) {}

  /// Replaces `enabled` (ascending, non-empty) by the enabled transitions of the smallest
  /// stubborn set found from a few start transitions.
  void reduce(const Tokens* m, std::vector<TransitionId>& enabled) {
    if (enabled.size() <= 1) return;
    best_.clear();
    constexpr std::size_t kStarts = 4;  // start transitions tried per marking
    const std::size_t step = std::max<std::size_t>(1, enabled.size() / kStarts);
    std::size_t bound = enabled.size();  // a set as big as this reduces nothing
    for (std::size_t k = 0; k < enabled.size(); k += step) {
      if (closure(m, enabled[k], bound)) {
        best_ = picked_;
        bound = best_.size();
      }
      if (bound == 1) break;
    }
    if (best_.empty()) return;  // every closure had all enabled transitions
    std::sort(best_.begin(), best_.end());
    enabled = best_;
  }

 private:
  /// Builds the closure from `start`; false (abandoned) once it has `bound` enabled transitions.
  bool closure(const Tokens* m, TransitionId start, std::size_t bound) {
    if (++stamp_ == 0) {
      std::fill(in_set_.begin(), in_set_.end(), 0u);
      stamp_ = 1;
    }
    picked_.clear();
    work_.clear();
    auto add = [&](TransitionId t) {
      if (in_set_[t] == stamp_) return;
      in_set_[t] = stamp_;
      work_.push_back(t);
    };
    add(start);
    while (!work_.empty()) {
      const TransitionId t = work_.back();
      work_.pop_back();
      const auto& ft = f_.t[t];
      // Disabled: one reason, and every transition that could remove it (so that nothing
      // outside the set can enable t). An input or read place short of tokens: whatever adds
      // tokens there; an inhibitor place holding too many: whatever takes tokens from it.
      // (A transition's input arcs are followed by its read arcs in `arcs`.)
      const Arc* short_arc = nullptr;
      for (std::uint32_t k = ft.in_b; k < ft.rd_e && short_arc == nullptr; ++k)
        if (m[f_.arcs[k].place] < f_.arcs[k].weight) short_arc = &f_.arcs[k];
      if (short_arc != nullptr) {
        for (TransitionId u : f_.producers[short_arc->place]) add(u);
        continue;
      }
      const Arc* over_arc = nullptr;
      for (std::uint32_t k = ft.inh_b; k < ft.inh_e && over_arc == nullptr; ++k)
        if (m[f_.arcs[k].place] >= f_.arcs[k].weight) over_arc = &f_.arcs[k];
      if (over_arc != nullptr) {
        for (TransitionId u : f_.decreasers[over_arc->place]) add(u);
        continue;
      }
      // Enabled: every transition it conflicts with, either way. What can disable t: taking
      // tokens from a place it needs, adding to a place it inhibits on. What t can disable:
      // transitions needing a place t takes from, inhibited on a place t adds to.
      picked_.push_back(t);
      if (picked_.size() >= bound) return false;
      for (std::uint32_t k = ft.in_b; k < ft.rd_e; ++k)
        for (TransitionId u : f_.decreasers[f_.arcs[k].place]) add(u);
      for (std::uint32_t k = ft.inh_b; k < ft.inh_e; ++k)
        for (TransitionId u : f_.producers[f_.arcs[k].place]) add(u);
      for (std::uint32_t k = ft.ch_b; k < ft.ch_e; ++k) {
        const auto& c = f_.changes[k];
        for (TransitionId u : c.increase ? f_.inhibitor_holders[c.place] : f_.needers[c.place]) add(u);
      }
    }
    return true;
  }

  const FlatNet& f_;
  std::vector<std::uint32_t> in_set_;
  std::uint32_t stamp_ = 0;
  std::vector<TransitionId> work_, picked_, best_;
};

/// The stored reachability graph: successors of state v are targets[offsets[v] .. offsets[v+1]).
struct Graph {
  const Column<std::uint64_t>& offsets;
  const Column<std::uint32_t>& targets;
  std::uint64_t n;
};

/// A bit per state.
class Bits {
 public:
  explicit Bits(std::uint64_t n) : w_((n + 63) / 64, 0) {}
  void set(std::uint64_t i) noexcept { w_[i >> 6] |= std::uint64_t{1} << (i & 63); }
  [[nodiscard]] bool test(std::uint64_t i) const noexcept { return (w_[i >> 6] >> (i & 63)) & 1u; }
  [[nodiscard]] std::uint64_t count() const noexcept {
    std::uint64_t c = 0;
    for (std::uint64_t x : w_) c += static_cast<std::uint64_t>(std::popcount(x));
    return c;
  }

 private:
  std::vector<std::uint64_t> w_;
};

/// Extends `reach` to every state that can reach a state in it, by chaotic iteration: sweeps
/// over the successor lists, alternately ascending and descending state order, until a sweep
/// changes nothing. States are numbered breadth first, so most paths back towards the initial
/// state run through lower numbers and a couple of sweeps suffice; the bitset stays in cache.
/// Returns false (reach then under-approximates) if `max_sweeps` sweeps did not converge.
bool backward_closure_sweeps(const Graph& g, Bits& reach, int max_sweeps) {
  auto relax = [&](std::uint64_t v) {
    if (reach.test(v)) return false;
    for (std::uint64_t e = g.offsets[v]; e < g.offsets[v + 1]; ++e) {
      if (reach.test(g.targets[e])) {
        reach.set(v);
        return true;
      }
    }
    return false;
  };
  for (int sweep = 0; sweep < max_sweeps; ++sweep) {
    bool changed = false;
    if (sweep % 2 == 0) {
      for (std::uint64_t v = 0; v < g.n; ++v) changed |= relax(v);
    } else {
      for (std::uint64_t v = g.n; v-- > 0;) changed |= relax(v);
    }
    if (!changed) return true;
  }
  return false;
}

/// True when the graph has no cycle (Kahn's algorithm: peel states without predecessors; a
/// self-loop is a cycle).
bool acyclic(const Graph& g) {
  std::vector<std::uint32_t> indegree(g.n, 0);
  for (std::uint64_t e = 0; e < g.offsets[g.n]; ++e) ++indegree[g.targets[e]];
  std::vector<std::uint32_t> ready;
  for (std::uint64_t v = 0; v < g.n; ++v)
    if (indegree[v] == 0) ready.push_back(static_cast<std::uint32_t>(v));
  std::uint64_t peeled = 0;
  while (!ready.empty()) {
    const std::uint32_t v = ready.back();
    ready.pop_back();
    ++peeled;
    for (std::uint64_t e = g.offsets[v]; e < g.offsets[v + 1]; ++e)
      if (--indegree[g.targets[e]] == 0) ready.push_back(g.targets[e]);
  }
  return peeled == g.n;
}

/// Strongly connected components, numbered in completion order: a reverse topological order
/// of the condensation (an edge leaving component c enters a component numbered below c).
struct Components {
  std::vector<std::uint32_t> of;  // component of each state
  std::vector<bool> bottom;       // component never left
  std::uint32_t count = 0;
};

/// Pearce's space-efficient variant of Tarjan's algorithm (one word per state), iterative.
/// A component is bottom iff no member has an edge into an already completed component.
Components strongly_connected_components(const Graph& g) {
  const std::uint64_t n = g.n;
  std::vector<std::uint32_t> rindex(n, 0);  // 0 unvisited; DFS index while active; then component id
  std::vector<std::uint32_t> stack;
  struct Frame {
    std::uint32_t v;
    bool root;
    bool exits;
    std::uint64_t e;
  };
  std::vector<Frame> call;
  std::vector<bool> exits_of(n, false);
  Components c;
  std::uint32_t next_index = 1;
  auto component_id = static_cast<std::uint32_t>(n - 1);  // counts down, always above live indices
  auto completed = [&](std::uint32_t w) { return rindex[w] > component_id; };
  auto visit = [&](std::uint32_t v) {
    rindex[v] = next_index++;
    call.push_back({v, true, false, g.offsets[v]});
  };
  auto edge = [&](Frame& fr, std::uint32_t w) {
    if (completed(w)) {
      fr.exits = true;
    } else if (rindex[w] < rindex[fr.v]) {
      rindex[fr.v] = rindex[w];
      fr.root = false;
    }
  };
  for (std::uint64_t root = 0; root < n; ++root) {
    if (rindex[root] != 0) continue;
    visit(static_cast<std::uint32_t>(root));
    while (!call.empty()) {
      Frame& fr = call.back();
      if (fr.e < g.offsets[fr.v + 1]) {
        const std::uint32_t w = g.targets[fr.e];
        if (rindex[w] == 0) {
          visit(w);  // this edge is examined when w returns
          continue;
        }
        ++fr.e;
        edge(fr, w);
        continue;
      }
      const Frame done = fr;
      call.pop_back();
      if (done.root) {
        bool exits = done.exits;
        --next_index;
        while (!stack.empty() && rindex[done.v] <= rindex[stack.back()]) {
          const std::uint32_t w = stack.back();
          stack.pop_back();
          exits = exits || exits_of[w];
          rindex[w] = component_id;
          --next_index;
        }
        rindex[done.v] = component_id;
        c.bottom.push_back(!exits);
        --component_id;
      } else {
        exits_of[done.v] = done.exits;
        stack.push_back(done.v);
      }
      if (!call.empty()) {
        Frame& up = call.back();
        edge(up, g.targets[up.e++]);
      }
    }
  }
  c.count = static_cast<std::uint32_t>(c.bottom.size());
  for (std::uint64_t s = 0; s < n; ++s) rindex[s] = static_cast<std::uint32_t>(n - 1) - rindex[s];
  c.of = std::move(rindex);
  return c;
}

/// Exact EF closure over the condensation, in one pass in component order.
void backward_closure_components(const Graph& g, const Components& c, Bits& reach) {
  std::vector<bool> good(c.count, false);
  for (std::uint64_t s = 0; s < g.n; ++s)
    if (reach.test(s)) good[c.of[s]] = true;
  // Members grouped by component, components in order.
  std::vector<std::uint64_t> start(c.count + 1, 0);
  for (std::uint64_t s = 0; s < g.n; ++s) ++start[c.of[s] + 1];
  for (std::uint32_t k = 0; k < c.count; ++k) start[k + 1] += start[k];
  std::vector<std::uint32_t> members(g.n);
  {
    std::vector<std::uint64_t> fill(start.begin(), start.end() - 1);
    for (std::uint64_t s = 0; s < g.n; ++s) members[fill[c.of[s]]++] = static_cast<std::uint32_t>(s);
  }
  for (std::uint32_t k = 0; k < c.count; ++k) {
    for (std::uint64_t m = start[k]; m < start[k + 1] && !good[k]; ++m) {
      const std::uint32_t s = members[m];
      for (std::uint64_t e = g.offsets[s]; e < g.offsets[s + 1]; ++e) {
        if (good[c.of[g.targets[e]]]) {
          good[k] = true;
          break;
        }
      }
    }
  }
  for (std::uint64_t s = 0; s < g.n; ++s)
    if (good[c.of[s]]) reach.set(s);
}

template <typename Col>
std::vector<TransitionId> trace_to(std::uint32_t s, const Col& parent, const Col& via) {
  std::vector<TransitionId> trace;
  while (s != 0 && s != kNoState) {
    trace.push_back(via[s]);
    s = parent[s];
  }
  std::reverse(trace.begin(), trace.end());
  return trace;
}

}  // namespace

AnalysisResult analyse(const Net& net, const AnalysisOptions& options) {
  const auto started = std::chrono::steady_clock::now();
  AnalysisResult r;
  const std::size_t np = net.place_count();
  const std::size_t nt = net.transition_count();
  r.places = np;
  r.transitions = nt;
  if (options.compute_invariants) {
    r.invariants = compute_p_invariants(net, options.invariant_rows);
  } else {
    r.invariants.bounds.assign(np, std::nullopt);
    r.invariants.complete = false;
  }
  r.queries.reserve(options.queries.size());
  for (const ReachQuery& q : options.queries) r.queries.push_back({q.name, std::nullopt, 0, {}});

  const FlatNet flat(net);
  const std::vector<Tokens> m0 = net.initial_marking();
  r.reduced = options.reduce_deadlocks && !flat.has_priorities;
  std::optional<Stubborn> stubborn;
  if (r.reduced) stubborn.emplace(flat);
  const bool keep_graph = (options.liveness && !r.reduced) || options.decide_acyclic;

  // Field widths: structural bound where an invariant gives one, else start at 8 bits.
  std::vector<std::uint32_t> widths(np);
  for (PlaceId p = 0; p < np; ++p) {
    const auto& b = r.invariants.bounds[p];
    widths[p] = b ? bits_for(*b) : std::max<std::uint32_t>(std::max<std::uint32_t>(1, options.initial_width_bits), bits_for(m0[p]));
    widths[p] = std::max(widths[p], bits_for(m0[p]));
  }
  StateStore store{Layout(widths)};
  const bool check_covering = options.detect_unbounded && !r.invariants.covers_all();

  Column<std::uint32_t> parent, via;
  Column<std::uint64_t> offsets;
  Column<std::uint32_t> targets;
  std::vector<bool> fired(nt, false);

  std::vector<std::uint64_t> buf(store.layout().words(), 0);
  store.layout().encode(m0, buf.data());
  store.insert(buf.data(), store.hash(buf.data()));
  parent.push_back(kNoState);
  via.push_back(0);
  {
    UInt128 sum = 0;
    r.place_max = m0;
    for (Tokens v : m0) {
      sum += v;
      r.max_tokens_place = std::max(r.max_tokens_place, v);
    }
    r.max_tokens_marking = sum > std::numeric_limits<Tokens>::max() ? std::numeric_limits<Tokens>::max()
                                                                      : static_cast<Tokens>(sum);
  }

  std::vector<Tokens> cur(np), anc(np), nm(np);
  std::vector<TransitionId> fire_list;
  bool stopped = false;  // hit max_states or found unboundedness
  bool have_nonfinal_deadlock = false;

  // States are expanded in batches so that the hash-table and state-store cache misses of all
  // their successors overlap: phase 1 builds successors and prefetches their slots, phase 2
  // prefetches the stored marking a matching tag points to, phase 3 inserts in BFS order (so
  // numbering, parents and traces are exactly those of one-at-a-time BFS).
  constexpr std::uint64_t kBatch = 32;
  std::vector<Tokens> batch_m(kBatch * np);
  std::vector<UInt128> batch_sum(kBatch);
  std::vector<std::uint32_t> batch_first(kBatch + 1);
  std::vector<TransitionId> batch_fire;
  std::vector<std::uint64_t> hashes;
  std::vector<std::uint64_t> succ, parent_words;

  for (std::uint64_t base = 0; base < store.size() && !stopped;) {
    const std::uint64_t count = std::min<std::uint64_t>(kBatch, store.size() - base);
    // Phase 0: decode, list firable transitions, widen fields that a successor would overflow.
    batch_fire.clear();
    for (std::uint64_t b = 0; b < count && !stopped; ++b) {
      Tokens* m = batch_m.data() + b * np;
      store.decode(base + b, std::span<Tokens>(m, np));
      UInt128 sum = 0;
      for (std::size_t p = 0; p < np; ++p) sum += m[p];
      batch_sum[b] = sum;
      flat.firable(m, np, fire_list);
      if (stubborn) stubborn->reduce(m, fire_list);
      batch_first[b] = static_cast<std::uint32_t>(batch_fire.size());
      batch_fire.insert(batch_fire.end(), fire_list.begin(), fire_list.end());
      for (TransitionId t : fire_list) {
        const auto& f = flat.t[t];
        for (std::uint32_t k = f.ch_b; k < f.ch_e && !stopped; ++k) {
          const auto& c = flat.changes[k];
          if (!c.increase) continue;
          if (m[c.place] > std::numeric_limits<Tokens>::max() - c.amount) {
            // 64-bit overflow: unbounded for every practical purpose.
            r.bounded = false;
            r.unbounded_trace = trace_to(static_cast<std::uint32_t>(base + b), parent, via);
            r.unbounded_trace.push_back(t);
            stopped = true;
          } else if (m[c.place] + c.amount > store.layout().max_value(c.place)) {
            Layout wider = store.layout();
            wider.widen(c.place, m[c.place] + c.amount);
            store.relayout(std::move(wider));
          }
        }
      }
    }
    if (stopped) break;
    batch_first[count] = static_cast<std::uint32_t>(batch_fire.size());

    // Phase 1: successors, hashes, slot prefetch.
    const Layout& layout = store.layout();
    const std::uint32_t padded = layout.words();
    succ.resize(static_cast<std::size_t>(padded) * batch_fire.size());
    parent_words.resize(padded);
    hashes.resize(batch_fire.size());
    for (std::uint64_t b = 0; b < count; ++b) {
      const Tokens* m = batch_m.data() + b * np;
      store.load(base + b, parent_words.data());
      for (std::uint32_t k = batch_first[b]; k < batch_first[b + 1]; ++k) {
        const TransitionId t = batch_fire[k];
        fired[t] = true;
        std::uint64_t* sb = succ.data() + static_cast<std::size_t>(k) * padded;
        for (std::uint32_t w = 0; w < padded; ++w) sb[w] = parent_words[w];
        const auto& f = flat.t[t];
        for (std::uint32_t c = f.ch_b; c < f.ch_e; ++c) {
          const auto& ch = flat.changes[c];
          layout.set(sb, ch.place, ch.increase ? m[ch.place] + ch.amount : m[ch.place] - ch.amount);
        }
        hashes[k] = store.hash(sb);
        store.prefetch(hashes[k]);
      }
    }
    // Phase 2: prefetch the stored marking a matching tag points to.
    for (std::size_t k = 0; k < batch_fire.size(); ++k) store.prefetch_candidate(hashes[k]);

    // Phase 3: insert in BFS order.
    for (std::uint64_t b = 0; b < count && !stopped; ++b) {
      const std::uint64_t i = base + b;
      const Tokens* m = batch_m.data() + b * np;
      if (keep_graph) offsets.push_back(targets.size());
      if (batch_first[b] == batch_first[b + 1]) {
        ++r.deadlocks;
        if (options.is_final && options.is_final(std::span<const Tokens>(m, np))) {
          ++r.final_deadlocks;
        } else if (!have_nonfinal_deadlock) {
          have_nonfinal_deadlock = true;
          r.deadlock_trace = trace_to(static_cast<std::uint32_t>(i), parent, via);
        }
        continue;
      }
      for (std::uint32_t k = batch_first[b]; k < batch_first[b + 1]; ++k) {
        const TransitionId t = batch_fire[k];
        const std::uint64_t* sw = succ.data() + static_cast<std::size_t>(k) * padded;
        if (store.size() >= options.max_states && store.find(sw, hashes[k]) == kNoState) {
          stopped = true;  // a new state would exceed the bound
          break;
        }
        const auto [j, inserted] = store.insert(sw, hashes[k]);
        ++r.edges;
        if (keep_graph) targets.push_back(j);
        if (!inserted) continue;
        parent.push_back(static_cast<std::uint32_t>(i));
        via.push_back(t);
        const auto& f = flat.t[t];
        for (std::uint32_t c = f.ch_b; c < f.ch_e; ++c) {
          const auto& ch = flat.changes[c];
          if (!ch.increase) continue;
          Tokens& pm = r.place_max[ch.place];
          pm = std::max(pm, m[ch.place] + ch.amount);
          r.max_tokens_place = std::max(r.max_tokens_place, pm);
        }
        const auto sum = static_cast<UInt128>(static_cast<Int128>(batch_sum[b]) + f.sum_delta);
        r.max_tokens_marking = std::max(
            r.max_tokens_marking,
            sum > std::numeric_limits<Tokens>::max() ? std::numeric_limits<Tokens>::max() : static_cast<Tokens>(sum));

        if (check_covering) {
          // A new marking strictly covering a BFS ancestor, by a path that provably repeats,
          // proves unboundedness (analyser.hpp).
          std::copy(m, m + np, nm.begin());
          for (std::uint32_t c = f.ch_b; c < f.ch_e; ++c) {
            const auto& ch = flat.changes[c];
            nm[ch.place] = ch.increase ? m[ch.place] + ch.amount : m[ch.place] - ch.amount;
          }
          // Walk up the BFS tree, keeping the lowest priority on the path from ancestor a to
          // the new marking (the path's transitions are via[] of the nodes below a).
          std::int32_t lowest = f.priority;
          for (std::uint32_t a = static_cast<std::uint32_t>(i); !stopped;) {
            store.decode(a, anc);
            bool ge = true, gt = false, repeats = true;
            for (PlaceId p = 0; p < np && ge; ++p) {
              ge = nm[p] >= anc[p];
              if (nm[p] > anc[p]) {
                gt = true;
                // The path fires again from the bigger marking if no inhibitor tests a grown
                // place and no unconditional transition that could preempt the path reads one.
                repeats = repeats && !flat.inhibited[p] && flat.preemptor_priority[p] <= lowest;
              }
            }
            if (ge && gt && repeats) {
              r.bounded = false;
              r.unbounded_trace = trace_to(j, parent, via);
              stopped = true;
            }
            if (parent[a] == kNoState) break;
            lowest = std::min(lowest, flat.t[via[a]].priority);
            a = parent[a];
          }
          if (stopped) break;
        }
      }
    }
    base += count;
  }
  if (keep_graph) {
    while (offsets.size() < store.size()) offsets.push_back(targets.size());
    offsets.push_back(targets.size());
  }

  r.states = store.size();
  r.complete = !stopped;
  // A complete reduced graph misses markings: only the deadlock verdict carries over.
  const bool whole = r.complete && !r.reduced;
  if (whole) r.bounded = true;
  if (r.max_tokens_place > 1) r.one_safe = false;
  else if (whole) r.one_safe = true;
  r.marking_bits = store.layout().bits();
  r.state_bytes = store.bytes();

  if (whole) {
    for (TransitionId t = 0; t < nt; ++t)
      if (!fired[t]) r.dead_transitions.push_back(t);
    r.quasi_live = r.dead_transitions.empty();
  }

  if (r.complete && options.decide_acyclic) r.acyclic = acyclic(Graph{offsets, targets, r.states});
  if (r.complete && keep_graph && options.liveness && !r.reduced) {
    const Graph g{offsets, targets, r.states};
    std::optional<Components> comps;
    auto components = [&]() -> const Components& {
      if (!comps) comps = strongly_connected_components(g);
      return *comps;
    };
    // EF closure: cheap sweeps first (they converge in a few passes on most graphs), the exact
    // component-based closure if they do not.
    auto closure = [&](Bits& reach) {
      if (!backward_closure_sweeps(g, reach, options.closure_sweeps)) backward_closure_components(g, components(), reach);
    };

    // Live: every transition can fire in every bottom component (one is reached from every
    // reachable marking and never left). If every state can return to the initial one, the
    // graph is one component and liveness is quasi-liveness.
    if (r.deadlocks > 0 && nt > 0) {
      r.live = false;
    } else {
      Bits home(r.states);
      home.set(0);
      closure(home);
      if (home.count() == r.states) {
        r.live = r.quasi_live;
      } else {
        const Components& c = components();
        std::vector<std::uint32_t> bottom_index(c.count, kNoState);
        std::uint32_t bottoms = 0;
        for (std::uint32_t k = 0; k < c.count; ++k)
          if (c.bottom[k]) bottom_index[k] = bottoms++;
        const std::uint64_t words = (nt + 63) / 64;
        if (static_cast<std::uint64_t>(bottoms) * words * 8 <= (std::uint64_t{256} << 20)) {
          std::vector<std::uint64_t> seen(bottoms * words, 0);
          for (std::uint64_t s = 0; s < r.states; ++s) {
            const std::uint32_t b = bottom_index[c.of[s]];
            if (b == kNoState) continue;
            store.decode(s, cur);
            flat.firable(cur.data(), np, fire_list);
            for (TransitionId t : fire_list) seen[b * words + t / 64] |= std::uint64_t{1} << (t % 64);
          }
          bool live = true;
          for (std::uint32_t b = 0; b < bottoms && live; ++b)
            for (TransitionId t = 0; t < nt && live; ++t) live = (seen[b * words + t / 64] >> (t % 64)) & 1u;
          r.live = live;
        }
      }
    }

    for (std::size_t qi = 0; qi < options.queries.size(); ++qi) {
      const ReachQuery& q = options.queries[qi];
      ReachQueryResult& out = r.queries[qi];
      Bits reach(r.states);
      for (std::uint64_t s = 0; s < r.states; ++s) {
        store.decode(s, cur);
        if (q.to && q.to(cur)) reach.set(s);
      }
      closure(reach);
      std::uint32_t first = kNoState;
      for (std::uint64_t s = 0; s < r.states; ++s) {
        if (reach.test(s)) continue;
        store.decode(s, cur);
        if (q.from && !q.from(cur)) continue;
        ++out.violations;
        if (first == kNoState) first = static_cast<std::uint32_t>(s);
      }
      out.holds = out.violations == 0;
      if (first != kNoState) out.trace = trace_to(first, parent, via);
    }
  }

  r.graph_bytes = parent.bytes() + via.bytes() + offsets.bytes() + targets.bytes();
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
  return r;
}

std::string format_trace(const Net& net, std::span<const TransitionId> trace) {
  std::string out;
  for (TransitionId t : trace) {
    if (!out.empty()) out += ' ';
    out += net.transition(t).id;
  }
  return out;
}

}  // namespace gannet::engine
