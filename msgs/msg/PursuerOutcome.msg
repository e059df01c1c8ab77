# What one pursuer earned in a round that ended: rewards (evaders of its group captured) and
# punishments (evaders of its group still free when the coalition's life expired).
uint32 pursuer_id
bool participated
uint32 rewards
uint32 punishments
