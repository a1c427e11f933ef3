#include "board/common/stack.hpp"

namespace aware::board {

Status health_task(Stack& s, const FrameInfo& f) {
  const Mode mode = s.exec_status != nullptr ? s.exec_status->mode : f.mode;
  return tasks::health_step(s.health_cfg, s.inputs, mode, s.start, f.start, &s.health);
}

}  // namespace aware::board
