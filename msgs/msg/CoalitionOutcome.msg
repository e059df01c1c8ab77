# Rewards and punishments of round `round`, published when it ends (at tick `tick`), before the
# next round's inquiry. A pursuer applies each round's outcome once.
uint32 round
uint64 tick
PursuerOutcome[] outcomes
