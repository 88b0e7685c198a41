POS above = OFFS(pick, 0, 0, 100)
POS pick = XYZPR(350, 0, 50, -90, 0)
POS loop = OFFS(loop, 0, 0, 10)
MOVEJ above
MOVEJ loop
