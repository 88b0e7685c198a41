# A full circle of radius 60 mm around (350, 0, 150), as two half-circle arcs.
# MOVEC target VIA point: the target comes first, the point the arc passes through after VIA.

POS east  = XYZPR(410, 0, 150, -90, 0)
POS north = XYZPR(350, 60, 150, -90, 0)
POS west  = XYZPR(290, 0, 150, -90, 0)
POS south = XYZPR(350, -60, 150, -90, 0)

SPEED 40
MOVEJ OFFS(east, 0, 0, 50)
MOVES east SPEED 100 mm/s
MOVEC west VIA north SPEED 60 mm/s    # first half, through the north point
MOVEC east VIA south SPEED 60 mm/s    # second half, back to the start
MOVES OFFS(east, 0, 0, 50) SPEED 100 mm/s
