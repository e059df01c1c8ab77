# An evader as the world sees it. A captured evader has left the grid; cell keeps its last cell.
uint32 id
GridCell cell
# Pursuit difficulty d_i (eq. 2): how many of the four neighbours must be blocked to capture it.
uint8 difficulty
bool captured
# Tick at which it was captured (meaningful only when captured is true).
uint64 captured_tick
