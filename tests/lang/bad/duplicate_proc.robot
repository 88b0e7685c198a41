PROC wave()
  OPEN
END
PROC wave(a, a)
  CLOSE
END
CALL wave()
