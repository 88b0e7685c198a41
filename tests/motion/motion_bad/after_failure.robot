# After a failed move the position is unknown: no follow-on zero-length warning or arc error.
POS a = XYZPR(300, 0, 200, -90, 0)
MOVEJ a
MOVEJ XYZPR(1000, 0, 200, -90, 0)
MOVEJ a
