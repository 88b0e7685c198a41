# Reachable in space but only past a joint limit, on every branch.
MOVEJ XYZPR(-300, 60, 200, -90, 0)
MOVES XYZPR(150, 0, 150, -90, 0)
