# The organizer's broadcast that opens coalition round `round` at tick `tick`: the evaders found,
# and the inquiry every pursuer answers with an InquiryResponse.
uint32 round
uint64 tick
EvaderSighting[] evaders
