# One group: the evaders it pursues and the pursuers that pursue them.
uint32 group_id
uint32[] evader_ids
uint32[] pursuer_ids
