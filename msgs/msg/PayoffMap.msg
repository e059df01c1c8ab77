# One part of a group's immediate payoff map (eq. 4). The group's map covers the window
# map_width x map_height at (map_origin_x, map_origin_y) of the grid; it travels as `parts`
# messages (every one under 64 KiB), part = 0 .. parts-1, each carrying the values of one
# window inside the map's: values[row * width + col] is the payoff of cell
# (origin_x + col, origin_y + row). The parts' windows do not overlap; cells of the map's
# window outside every part, and cells outside the map's window, pay 0. A receiver holds its
# group's map once it holds all `parts` parts of it (a lost part is re-sent with the round).
# Which episode of the run this belongs to (0-based; 0 when a run has one episode). Every
# receiver ignores messages of an episode other than its own, so nothing of one episode
# leaks into the next.
uint32 episode
# Which run this belongs to: drawn by the world node for each run (its `run_id` parameter) and
# learned by every agent from the world's first state, so a stale transient-local sample of an
# earlier run, or a sample of another run on the domain, is ignored. Not part of the
# trajectory hash.
uint32 run_id
uint32 round
uint32 group_id
uint32[] pursuer_ids
int32 map_origin_x
int32 map_origin_y
uint32 map_width
uint32 map_height
uint32 part
uint32 parts
int32 origin_x
int32 origin_y
uint32 width
uint32 height
float32[] values
