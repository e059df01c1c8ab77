# A pursuer's answer to the inquiry of `round`: what the organizer needs for eq. 3.
uint32 round
uint32 pursuer_id
GridCell cell
float64 confidence
float64 credit
float64 pursuit_range
