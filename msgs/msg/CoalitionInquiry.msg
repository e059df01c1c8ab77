# The organizer's broadcast that opens coalition round `round` at tick `tick`: the evaders found,
# and the inquiry every pursuer answers with an InquiryResponse.
# Which episode of the run this belongs to (0-based; 0 when a run has one episode). Every
# receiver ignores messages of an episode other than its own, so nothing of one episode
# leaks into the next.
uint32 episode
# Which run this belongs to: drawn by the world node for each run (its `run_id` parameter) and
# learned by every agent from the world's first state, so a stale transient-local sample of an
# earlier run, or a sample of another run on the domain, is ignored. Not part of the
# trajectory hash.
uint32 run_id
uint32 round
uint64 tick
EvaderSighting[] evaders
