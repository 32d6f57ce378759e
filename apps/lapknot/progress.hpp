#pragma once
// Progress on long work (study, demo, train, review show, rescore; issue 26.3): one line on
// stderr per step. On a terminal the line is rewritten in place (\r), so a long run shows where
// it is in a single line; otherwise (a pipe, a log, a test) every step is a line of its own, so a
// log keeps them all; with --quiet nothing is written. stdout (the results) is never touched.
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <functional>
#include <ostream>
#include <streambuf>
#include <string>
#include <utility>

#include "lapknot/engine/realtime.hpp"

namespace lapknot::cli {

class Progress {
 public:
  explicit Progress(bool quiet, std::FILE* out = stderr)
      : quiet_(quiet), out_(out), in_place_(isatty(fileno(out)) != 0), buffer_(*this), stream_(&buffer_) {}
  ~Progress() { finish(); }
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void step(const std::string& text) {
    if (quiet_) return;
    if (in_place_) {
      // Spaces over what is left of a longer previous line.
      const std::size_t pad = shown_ > text.size() ? shown_ - text.size() : 0;
      std::fprintf(out_, "\r%s%*s", text.c_str(), static_cast<int>(pad), "");
      shown_ = text.size();
    } else {
      std::fprintf(out_, "%s\n", text.c_str());
    }
    std::fflush(out_);
  }
  // A message that must stay (a warning): on a line of its own, even with --quiet.
  void note(const std::string& text) {
    finish();
    std::fprintf(out_, "%s\n", text.c_str());
  }
  // Ends a line rewritten in place, so that what follows starts on a fresh line.
  void finish() {
    if (shown_ > 0) std::fprintf(out_, "\n");
    shown_ = 0;
  }
  // For code that reports through a std::ostream (the study's plans): each line written is a step.
  std::ostream& stream() { return stream_; }

  // An on_tick for a session (SessionSpec, TrainOptions): a step at every second of session time,
  // "LABEL: 12 s of 600 s".
  std::function<void(const engine::RealtimeLoop&)> session_ticks(std::string label, double max_duration) {
    return [this, label = std::move(label), max_duration](const engine::RealtimeLoop& loop) {
      const auto per_second = static_cast<std::uint64_t>(std::llround(1.0 / loop.tick_length()));
      if (per_second == 0 || loop.tick_count() % per_second != 0) return;
      char text[64];
      std::snprintf(text, sizeof text, ": %.0f s of %g s", loop.time(), max_duration);
      step(label + text);
    };
  }

 private:
  // Collects what is written to stream() and hands each line to step().
  class LineBuffer final : public std::streambuf {
   public:
    explicit LineBuffer(Progress& owner) : owner_(owner) {}

   protected:
    int_type overflow(int_type c) override {
      if (c == traits_type::eof()) return traits_type::not_eof(c);
      if (c == '\n') {
        owner_.step(line_);
        line_.clear();
      } else {
        line_.push_back(static_cast<char>(c));
      }
      return c;
    }

   private:
    Progress& owner_;
    std::string line_;
  };

  bool quiet_;
  std::FILE* out_;
  bool in_place_;
  std::size_t shown_ = 0;  // characters of the line shown in place (0: none)
  LineBuffer buffer_;
  std::ostream stream_;
};

}  // namespace lapknot::cli
