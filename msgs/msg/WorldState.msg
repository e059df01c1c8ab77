# The world's state at the start of tick `tick` (lockstep: every live agent answers with a Move
# for this tick). Re-published unchanged when moves are missing; receivers treat a repeat as a
# request to re-send their answer.
# Which episode of the run this belongs to (0-based; 0 when a run has one episode). Every
# receiver ignores messages of an episode other than its own, so nothing of one episode
# leaks into the next.
uint32 episode
# Which run this belongs to: drawn by the world node for each run (its `run_id` parameter) and
# learned by every agent from the world's first state, so a stale transient-local sample of an
# earlier run, or a sample of another run on the domain, is ignored. Not part of the
# trajectory hash.
uint32 run_id
# When the state holds (what `ros2 topic delay` and plotting tools read), frame `map`. With
# use_sim_time: the sim time of the tick, as /clock carries it (tick x the sim step); without:
# the world node's clock (wall time) when the state was first published. A repeat of the state
# carries the same stamp, so a re-send is byte for byte the first. Not part of the trajectory
# hash.
std_msgs/Header header
uint64 tick
uint32 width
uint32 height
AgentPose[] pursuers
EvaderStatus[] evaders
# True on the final state of the episode (all captured or the iteration cap reached).
bool finished
