# palletize.robot with fly-by zones at the approach points above the feeder and the pallet:
# the lift, the transfer and the descent blend into one motion. The pick and place points stay
# FINE (the gripper works there), and so does every point before a stop.

POS feeder = XYZPR(300, -150, 100, -90, 0)
POS pallet = XYZPR(330, 20, 100, -90, 0)     # first pallet slot
JPOS safe  = JOINTS(0, 110, -90, -90, 0)

# Pick from `from`, place at `to`, approaching each from `clear` mm above.
PROC transfer(from, to, clear)
  MOVEJ OFFS(from, 0, 0, clear) ZONE 25 mm
  MOVES from SPEED 20%
  CLOSE
  MOVES OFFS(from, 0, 0, clear) SPEED 100 mm/s ZONE 30 mm
  MOVEJ OFFS(to, 0, 0, clear) ZONE 25 mm
  MOVES to SPEED 60 mm/s
  OPEN
  MOVES OFFS(to, 0, 0, clear) SPEED 100 mm/s ZONE 30 mm
END

SPEED 60
MOVEJ safe
OPEN
CALL transfer(feeder, pallet, 80)
CALL transfer(feeder, OFFS(pallet, 50, 0, 0), 80)
CALL transfer(feeder, OFFS(pallet, 100, 0, 0), 80)
CALL transfer(feeder, OFFS(pallet, 0, 60, 0), 80)
CALL transfer(feeder, OFFS(pallet, 50, 60, 0), 80)
CALL transfer(feeder, OFFS(pallet, 100, 60, 0), 80)
MOVEJ safe
REPEAT 2                 # signal "pallet full" with the gripper
  CLOSE
  DELAY 0.2
  OPEN
END
HOME
