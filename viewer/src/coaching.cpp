#include "lapknot/viewer/coaching.hpp"

#include <cstdio>

namespace lapknot::viewer {

std::string step_text(const std::vector<CoachThrow>& plan, std::size_t throws_done) {
  if (plan.empty()) return {};
  if (throws_done >= plan.size()) return "knot tied: let go of the tails";
  const CoachThrow& next = plan[throws_done];
  const char* wraps = next.wraps >= 2 ? "wrap twice" : "wrap once";
  const char* how = throws_done == 0 ? " round the left jaws"
                    : plan[throws_done - 1].right == next.right ? " the same way"
                                                                 : " the other way";
  char text[128];
  std::snprintf(text, sizeof text, "throw %zu of %zu: %s%s, pull the tail through", throws_done + 1, plan.size(), wraps,
                how);
  return text;
}

}  // namespace lapknot::viewer
