# A pursuer's id and the cell it occupies.
uint32 id
GridCell cell
