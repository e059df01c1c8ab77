# A pursuer's answer to the inquiry of `round`: what the organizer needs for eq. 3.
# Which episode of the run this belongs to (0-based; 0 when a run has one episode). Every
# receiver ignores messages of an episode other than its own, so nothing of one episode
# leaks into the next.
uint32 episode
uint32 round
uint32 pursuer_id
GridCell cell
float64 confidence
float64 credit
float64 pursuit_range
