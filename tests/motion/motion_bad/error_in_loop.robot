# The same unreachable target in every pass is reported once, with where it was reached from.
POS a = XYZPR(300, 0, 200, -90, 0)
PROC visit(p)
  MOVEJ p
  MOVEJ a
END
REPEAT 3
  CALL visit(XYZPR(300, 0, 900, -90, 0))
END
