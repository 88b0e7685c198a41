PROC place(target, height)
  MOVES OFFS(target, 0, 0, height)
END
POS pick = XYZPR(350, 0, 50, -90, 0)
MOVEJ 0, 90, -90, -90
MOVES 350, 0, 100, 0, 90
POS bad = XYZPR(350, 0, 50, -90)
CALL place(pick)
MOVEJ pick
