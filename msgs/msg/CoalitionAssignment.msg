# The coalitions of round `round`, formed at tick `tick`. They live until `expires_tick`
# (tick + life), or until an evader is captured, whichever comes first.
# Which episode of the run this belongs to (0-based; 0 when a run has one episode). Every
# receiver ignores messages of an episode other than its own, so nothing of one episode
# leaks into the next.
uint32 episode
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
