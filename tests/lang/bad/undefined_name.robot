POS pick = XYZPR(350, 0, 50, -90, 0)
MOVES pikc
MOVES OFFS(pikc, 0, 0, 100)
MOVEJ pick
CALL plase(pick)
MOVES xyzpr
