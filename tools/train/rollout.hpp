// How a worker closes an episode in its rollout segment (tools/train/trainer.cpp). Each act()
// leaves one transition pending (its state s_T and action stored at index `steps`, its reward
// still accruing); the next act() counts it. When the flight ends no next state is observed:
//  - a termination (divergence): the pending transition is counted, done, with no future
//    (bootstrap 0);
//  - the time limit: the future goes on, but s_{T+1} was never seen. The pending transition is
//    dropped and the one before it (of this episode and this segment) is closed with the value of
//    the state it led to, V(s_T), which was computed when s_T was acted on.
// (Bootstrapping the pending transition with its own V(s_T) would credit it with the value of the
// state it started from.) Returns the transitions counted (0 or 1).
#pragma once

#include <cstdint>

namespace aware::tools::train {

inline int close_episode(bool terminated, int episode_steps, int* steps, const float* value, float* bootstrap,
                         std::uint8_t* done) {
  const int t = *steps;
  if (terminated) {
    done[t] = 1;
    bootstrap[t] = 0.0f;
    ++*steps;
    return 1;
  }
  if (episode_steps > 0 && t > 0) {
    done[t - 1] = 1;
    bootstrap[t - 1] = value[t];
  }
  return 0;
}

}  // namespace aware::tools::train
