# The tip crosses the base axis: the base would have to turn half a turn in no time.
MOVEJ XYZPR(-69.3, 40, 700, 90, 0)
MOVES XYZPR(69.3, -40, 700, 90, 0) SPEED 50 mm/s
