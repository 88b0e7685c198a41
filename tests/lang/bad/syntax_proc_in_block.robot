REPEAT 2
  PROC inner()
    HOME
  END
END
