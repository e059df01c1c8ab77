# The coalitions of round `round`, formed at tick `tick`. They live until `expires_tick`
# (tick + life), or until an evader is captured, whichever comes first.
uint32 round
uint64 tick
uint64 expires_tick
# Reorganizations counted so far in the episode (the flexibility degree, Section 6).
uint32 flexibility
Coalition[] coalitions
