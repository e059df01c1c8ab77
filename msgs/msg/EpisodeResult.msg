# Published by the world when the episode ends; the same fields as the result JSON but the
# world node's `timing` (docs/TRACE.md), converted both ways by world::result.
# Which episode of the run this belongs to (0-based; 0 when a run has one episode). Every
# receiver ignores messages of an episode other than its own, so nothing of one episode
# leaks into the next.
uint32 episode
# Which run this belongs to: drawn by the world node for each run (its `run_id` parameter) and
# learned by every agent from the world's first state, so a stale transient-local sample of an
# earlier run, or a sample of another run on the domain, is ignored. Not part of the
# trajectory hash.
uint32 run_id
string case_name
uint64 seed
uint64 iterations
bool captured_all
uint32 evaders_captured
uint32 flexibility
uint32 flexibility_retargets
string trajectory_hash
# Agent moves that did not arrive before the per-tick deadline (the agent stayed in place).
uint32 missed_moves
# Coalition rounds held: the assignments the world saw.
uint32 rounds
