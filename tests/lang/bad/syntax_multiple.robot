# three independent syntax errors, one per line, and no follow-on errors
MOVEJ 0, 90, -90, -90, 0,
REPEAT 2 times
  OPEN
  CLOSE )
END
MOVEC p VIA
HOME
