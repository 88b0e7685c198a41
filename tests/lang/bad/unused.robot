POS spare = XYZPR(350, 0, 50, -90, 0)
JPOS park = JOINTS(0, 90, -90, -90, 0)
PROC never()
  HOME
END
MOVEJ park
