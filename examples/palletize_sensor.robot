# Palletize parts as a sensor reports them: wait for a part at the feeder (at most 10 s),
# pick it with a vacuum valve, and skip a slot when no part came. Try it with an I/O scenario:
#   robolang dryrun examples/palletize_sensor.robot --io parts.toml

INPUT part = IN[3]                       # part present at the feeder
OUTPUT vacuum = OUT[1]                   # suction cup valve

POS feeder = XYZPR(300, -150, 100, -90, 0)
POS pallet = XYZPR(330, 20, 100, -90, 0)  # first pallet slot
JPOS safe  = JOINTS(0, 110, -90, -90, 0)
VAR clear = 80 mm
VAR placed = 0

SPEED 60
MOVEJ safe
FOR row = 0 TO 1
  FOR column = 0 TO 2
    VAR slot = OFFS(pallet, column * 50, row * 60, 0)
    MOVEJ OFFS(feeder, 0, 0, clear)
    WAIT part ON TIMEOUT 10 s
    ON TIMEOUT
      MOVEJ safe                         # no part: step back and leave this slot empty
      CONTINUE
    END
    MOVES feeder SPEED 20%
    SET vacuum ON
    DELAY 0.3
    MOVES OFFS(feeder, 0, 0, clear) SPEED 100 mm/s
    MOVEJ OFFS(slot, 0, 0, clear)
    MOVES slot SPEED 60 mm/s
    SET vacuum OFF
    placed = placed + 1
    MOVES OFFS(slot, 0, 0, clear) SPEED 100 mm/s
  END
END
IF placed == 0 THEN                      # nothing came: signal it with the gripper
  CLOSE
  OPEN
END
HOME
