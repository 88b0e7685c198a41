# Stack parts from a feeder onto a 2 x 3 pallet, using PROC, two nested FOR loops, REPEAT and OFFS.

POS feeder = XYZPR(300, -150, 100, -90, 0)
POS pallet = XYZPR(330, 20, 100, -90, 0)     # first pallet slot
JPOS safe  = JOINTS(0, 110, -90, -90, 0)

# Pick from `from`, place at `to`, approaching each from `clear` mm above.
PROC transfer(from, to, clear)
  MOVEJ OFFS(from, 0, 0, clear)
  MOVES from SPEED 20%
  CLOSE
  MOVES OFFS(from, 0, 0, clear) SPEED 100 mm/s
  MOVEJ OFFS(to, 0, 0, clear)
  MOVES to SPEED 60 mm/s
  OPEN
  MOVES OFFS(to, 0, 0, clear) SPEED 100 mm/s
END

SPEED 60
MOVEJ safe
OPEN
FOR row = 0 TO 1                   # 2 rows, 60 mm apart
  FOR column = 0 TO 2              # 3 slots a row, 50 mm apart
    CALL transfer(feeder, OFFS(pallet, column * 50, row * 60, 0), 80)
  END
END
# the pallet is full
MOVEJ safe
REPEAT 2                 # signal "pallet full" with the gripper
  CLOSE
  DELAY 0.2
  OPEN
END
HOME
