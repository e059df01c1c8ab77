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
# Which run this belongs to: drawn by the world node for each run (its `run_id` parameter) and
# learned by every agent from the world's first state, so a stale transient-local sample of an
# earlier run, or a sample of another run on the domain, is ignored. Not part of the
# trajectory hash.
uint32 run_id
uint64 tick
uint8 role
uint32 agent_id
uint8 action
