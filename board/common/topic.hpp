// Topics in the spirit of PX4's uORB, without the broker: a topic holds the last message its one
// producer published, with a sequence number and a stamp; a reader keeps the sequence it last
// took, so "is there something new for me" is part of the topic, not a flag someone must clear.
// Everything is a value in the board's static stack: no registration, no heap.
#pragma once

#include <cstdint>

#include "core/time.hpp"

namespace aware::board {

template <class T>
class Topic {
 public:
  // Producer: fill the message in place (large messages are never copied), then publish.
  T& edit() { return msg_; }
  void publish(TimeNs stamp) {
    stamp_ = stamp;
    ++seq_;
  }
  void publish(const T& m, TimeNs stamp) {
    msg_ = m;
    publish(stamp);
  }

  const T& get() const { return msg_; }
  TimeNs stamp() const { return stamp_; }
  std::uint64_t seq() const { return seq_; }  // 0: never published
  bool published() const { return seq_ != 0; }

 private:
  T msg_{};
  TimeNs stamp_{};
  std::uint64_t seq_ = 0;
};

// One consumer's position on one topic.
class Reader {
 public:
  // True once for every publication since the last call (several publications count as one).
  template <class T>
  bool take_new(const Topic<T>& t) {
    if (t.seq() == seen_) return false;
    seen_ = t.seq();
    return true;
  }

 private:
  std::uint64_t seen_ = 0;
};

// A read-only view of a large product that stays in its producer's state (the panorama's images,
// the ScanBlock, the LIO map): valid until the producer's next run, and every reader runs after
// the producer in the same major frame.
template <class T>
struct View {
  const T* of = nullptr;
  const T& operator*() const { return *of; }
  const T* operator->() const { return of; }
};

// Producers and consumers by row name (kTaskTable) or "board"; the table in topics.hpp lists
// every topic, and a test checks the names against the task table.
struct TopicSpec {
  const char* name;
  const char* producer;
  const char* consumers;  // comma-separated
};

namespace detail {
constexpr bool same(const char* a, const char* b, int n) {  // a == b[0, n)
  int i = 0;
  for (; i < n; ++i)
    if (a[i] != b[i] || a[i] == '\0') return false;
  return a[i] == '\0';
}
template <class Table>
constexpr bool is_row(const Table& rows, const char* name, int n) {
  if (same("board", name, n)) return true;
  for (const auto& r : rows)
    if (same(r.name, name, n)) return true;
  return false;
}
}  // namespace detail

// Every producer and every consumer of every topic is a row of the task table or "board".
template <class Topics, class Table>
constexpr bool topics_match_rows(const Topics& topics, const Table& rows) {
  for (const auto& t : topics) {
    int n = 0;
    while (t.producer[n] != '\0') ++n;
    if (!detail::is_row(rows, t.producer, n)) return false;
    const char* c = t.consumers;  // at least one, none empty
    while (true) {
      n = 0;
      while (c[n] != '\0' && c[n] != ',') ++n;
      if (n == 0 || !detail::is_row(rows, c, n)) return false;
      if (c[n] == '\0') break;
      c += n + 1;
    }
  }
  return true;
}

}  // namespace aware::board
