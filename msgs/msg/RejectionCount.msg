# How many samples of one publisher a node refused for one reason (docs/RELIABILITY.md).
string reason
# The publisher: the DDS writer's GUID, 32 hex digits.
string publisher
uint64 count
