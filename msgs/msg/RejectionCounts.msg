# The world's count of the samples it refused (a hello for a node already bound to another
# participant, a move or an assignment from a participant not bound to the role it claims, one
# of another run, one its checks refuse), per reason and publisher. Published when the counts
# change, at most once a second, and once when the run ends; transient local, so a late
# `ros2 topic echo` sees the latest.
# Which episode of the run this belongs to (0-based; 0 when a run has one episode). Every
# receiver ignores messages of an episode other than its own, so nothing of one episode
# leaks into the next.
uint32 episode
# Which run this belongs to: drawn by the world node for each run (its `run_id` parameter) and
# learned by every agent from the world's first state, so a stale transient-local sample of an
# earlier run, or a sample of another run on the domain, is ignored. Not part of the
# trajectory hash.
uint32 run_id
# Every refused sample so far in the run.
uint64 total
RejectionCount[] counts
