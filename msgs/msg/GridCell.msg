# One cell of the pursuit grid. x grows to the right (column), y grows downwards (row).
int32 x
int32 y
