# A longer gripper and a work table given once as a frame: move the table by changing one line.

TOOL 160 mm                              # tool centre point 160 mm from the wrist pitch axis
FRAME table = 300, -80, 40, 25           # table origin (mm) and its rotation about z (deg)

POS corner = XYZPR(0, 0, 60, -90, 0)     # in table coordinates
VAR clear = 50 mm

MOVEJ OFFS(corner, 0, 0, clear) IN table
MOVES corner IN table SPEED 50 mm/s
FOR side = 1 TO 4                        # trace a 60 mm square on the table, corner by corner
  VAR angle = side * 90 deg - 135 deg
  VAR x = 30 mm + 30 mm * ROUND(COS(angle))
  VAR y = 30 mm + 30 mm * ROUND(SIN(angle))
  MOVES OFFS(corner, x, y, 0) IN table SPEED 50 mm/s
END
MOVES OFFS(corner, 0, 0, clear) IN table SPEED 100 mm/s
HOME
