# The coalitions of round `round`, formed at tick `tick`. They live until `expires_tick`
# (tick + life), or until an evader is captured, whichever comes first.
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
uint64 expires_tick
# Reorganizations counted so far in the episode (the flexibility degree, Section 6).
uint32 flexibility
# The degree by the paper's own wording, so far: coalitions in which a pursuer changed its
# target evader. Only the organizer knows the targets (from the memberships), so the world
# reads this count from here, as it reads `flexibility`.
uint32 flexibility_retargets
Coalition[] coalitions
