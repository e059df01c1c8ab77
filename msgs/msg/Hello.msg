# Sent by every node until it sees the world's first state: the world starts the episode only
# when every expected node has said hello.
uint8 ROLE_WORLD=0
uint8 ROLE_ORGANIZER=1
uint8 ROLE_PURSUER=2
uint8 ROLE_EVADER=3
uint8 role
uint32 id
string node_name
