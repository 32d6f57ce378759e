#pragma once
// The step a trainee is on, in their words, from the throws an exercise's knot needs and how many
// the crossing tracker has read so far (GL-free).
#include <cstddef>
#include <string>
#include <vector>

namespace lapknot::viewer {

struct CoachThrow {
  int wraps = 1;       // 1 single, 2 double (surgeon's)
  bool right = true;   // the sense the assessment reads
};

// "throw 1 of 2: wrap twice round the left jaws, pull the tail through", "throw 2 of 3: wrap once
// the other way, pull the tail through", then "knot tied: let go of the tails". "" without a plan.
std::string step_text(const std::vector<CoachThrow>& plan, std::size_t throws_done);

}  // namespace lapknot::viewer
