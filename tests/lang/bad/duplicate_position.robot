POS pick = XYZPR(350, 0, 50, -90, 0)
JPOS park = JOINTS(0, 90, -90, -90, 0)
POS pick = XYZPR(300, 0, 50, -90, 0)
MOVEJ pick
MOVEJ park
