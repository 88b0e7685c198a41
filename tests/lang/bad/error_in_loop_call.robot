# a unit mistake inside a procedure, reached in a loop: the chain shows how
PROC lift(target, height)
  MOVES OFFS(target, 0, 0, height)
END
POS pick = XYZPR(350, 0, 50, -90, 0)
REPEAT 3
  CALL lift(pick, 20 deg)
END
