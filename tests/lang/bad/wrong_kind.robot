JPOS park = JOINTS(0, 90, -90, -90, 0)
POS pick = XYZPR(350, 0, 50, -90, 0)
MOVES park
MOVEC pick VIA park
POS up = OFFS(park, 0, 0, 100)
MOVEJ 5
MOVEJ OFFS(pick, pick, 0, 0)
