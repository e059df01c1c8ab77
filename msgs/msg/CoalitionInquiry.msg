# The organizer's broadcast that opens coalition round `round` at tick `tick`: the evaders found,
# and the inquiry every pursuer answers with an InquiryResponse.
# Which episode of the run this belongs to (0-based; 0 when a run has one episode). Every
# receiver ignores messages of an episode other than its own, so nothing of one episode
# leaks into the next.
uint32 episode
uint32 round
uint64 tick
EvaderSighting[] evaders
