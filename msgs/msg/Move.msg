# An agent's chosen action for one tick. Idempotent: the world keeps the first move per
# (tick, role, agent_id) and drops repeats, moves for other ticks and unknown ids.
uint8 ROLE_PURSUER=0
uint8 ROLE_EVADER=1
uint8 ACTION_UP=0
uint8 ACTION_DOWN=1
uint8 ACTION_LEFT=2
uint8 ACTION_RIGHT=3
uint8 ACTION_STAY=4
# Which episode of the run this belongs to (0-based; 0 when a run has one episode). Every
# receiver ignores messages of an episode other than its own, so nothing of one episode
# leaks into the next.
uint32 episode
uint64 tick
uint8 role
uint32 agent_id
uint8 action
