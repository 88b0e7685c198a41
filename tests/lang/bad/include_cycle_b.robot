POS p = XYZPR(350, 0, 100, -90, 0)
INCLUDE "include_cycle_a.robot"
