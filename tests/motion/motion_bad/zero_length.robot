# Moving to where the arm already is.
POS a = XYZPR(300, 0, 200, -90, 0)
MOVEJ a
MOVES a
