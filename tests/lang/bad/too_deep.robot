REPEAT 2
  REPEAT 2
    REPEAT 2
      REPEAT 2
        REPEAT 2
          REPEAT 2
            REPEAT 2
              REPEAT 2
                REPEAT 2
                  REPEAT 2
                    REPEAT 2
                      REPEAT 2
                        REPEAT 2
                          REPEAT 2
                            REPEAT 2
                              REPEAT 2
                                REPEAT 2
                                  REPEAT 2
                                    REPEAT 2
                                      REPEAT 2
                                        REPEAT 2
                                          REPEAT 2
                                            REPEAT 2
                                              REPEAT 2
                                                REPEAT 2
                                                  REPEAT 2
                                                    REPEAT 2
                                                      REPEAT 2
                                                        REPEAT 2
                                                          REPEAT 2
                                                            REPEAT 2
                                                              REPEAT 2
                                                                REPEAT 2
                                                                  REPEAT 2
                                                                    REPEAT 2
                                                                      REPEAT 2
                                                                        REPEAT 2
                                                                          REPEAT 2
                                                                            REPEAT 2
                                                                              REPEAT 2
                                                                                REPEAT 2
                                                                                  REPEAT 2
                                                                                    REPEAT 2
                                                                                      REPEAT 2
                                                                                        REPEAT 2
                                                                                          REPEAT 2
                                                                                            REPEAT 2
                                                                                              REPEAT 2
                                                                                                REPEAT 2
                                                                                                  REPEAT 2
                                                                                                    REPEAT 2
                                                                                                      REPEAT 2
                                                                                                        REPEAT 2
                                                                                                          REPEAT 2
                                                                                                            REPEAT 2
                                                                                                              REPEAT 2
                                                                                                                REPEAT 2
                                                                                                                  REPEAT 2
                                                                                                                    REPEAT 2
                                                                                                                      REPEAT 2
                                                                                                                        REPEAT 2
                                                                                                                          REPEAT 2
                                                                                                                            REPEAT 2
                                                                                                                              REPEAT 2
                                                                                                                                REPEAT 2
                                                                                                                                  REPEAT 2
                                                                                                                                    REPEAT 2
                                                                                                                                      REPEAT 2
                                                                                                                                        REPEAT 2
                                                                                                                                          REPEAT 2
                                                                                                                                            REPEAT 2
                                                                                                                                              REPEAT 2
                                                                                                                                                REPEAT 2
                                                                                                                                                  REPEAT 2
                                                                                                                                                    REPEAT 2
                                                                                                                                                      REPEAT 2
                                                                                                                                                        REPEAT 2
                                                                                                                                                          REPEAT 2
                                                                                                                                                            REPEAT 2
                                                                                                                                                              REPEAT 2
                                                                                                                                                                REPEAT 2
                                                                                                                                                                  REPEAT 2
                                                                                                                                                                    REPEAT 2
                                                                                                                                                                      REPEAT 2
                                                                                                                                                                        REPEAT 2
                                                                                                                                                                          REPEAT 2
                                                                                                                                                                            REPEAT 2
                                                                                                                                                                              REPEAT 2
                                                                                                                                                                                REPEAT 2
                                                                                                                                                                                  REPEAT 2
                                                                                                                                                                                    REPEAT 2
                                                                                                                                                                                      REPEAT 2
                                                                                                                                                                                        REPEAT 2
                                                                                                                                                                                          REPEAT 2
                                                                                                                                                                                            REPEAT 2
                                                                                                                                                                                              REPEAT 2
                                                                                                                                                                                                REPEAT 2
                                                                                                                                                                                                  REPEAT 2
                                                                                                                                                                                                    REPEAT 2
                                                                                                                                                                                                      REPEAT 2
                                                                                                                                                                                                        REPEAT 2
                                                                                                                                                                                                          OPEN
                                                                                                                                                                                                        END
                                                                                                                                                                                                      END
                                                                                                                                                                                                    END
                                                                                                                                                                                                  END
                                                                                                                                                                                                END
                                                                                                                                                                                              END
                                                                                                                                                                                            END
                                                                                                                                                                                          END
                                                                                                                                                                                        END
                                                                                                                                                                                      END
                                                                                                                                                                                    END
                                                                                                                                                                                  END
                                                                                                                                                                                END
                                                                                                                                                                              END
                                                                                                                                                                            END
                                                                                                                                                                          END
                                                                                                                                                                        END
                                                                                                                                                                      END
                                                                                                                                                                    END
                                                                                                                                                                  END
                                                                                                                                                                END
                                                                                                                                                              END
                                                                                                                                                            END
                                                                                                                                                          END
                                                                                                                                                        END
                                                                                                                                                      END
                                                                                                                                                    END
                                                                                                                                                  END
                                                                                                                                                END
                                                                                                                                              END
                                                                                                                                            END
                                                                                                                                          END
                                                                                                                                        END
                                                                                                                                      END
                                                                                                                                    END
                                                                                                                                  END
                                                                                                                                END
                                                                                                                              END
                                                                                                                            END
                                                                                                                          END
                                                                                                                        END
                                                                                                                      END
                                                                                                                    END
                                                                                                                  END
                                                                                                                END
                                                                                                              END
                                                                                                            END
                                                                                                          END
                                                                                                        END
                                                                                                      END
                                                                                                    END
                                                                                                  END
                                                                                                END
                                                                                              END
                                                                                            END
                                                                                          END
                                                                                        END
                                                                                      END
                                                                                    END
                                                                                  END
                                                                                END
                                                                              END
                                                                            END
                                                                          END
                                                                        END
                                                                      END
                                                                    END
                                                                  END
                                                                END
                                                              END
                                                            END
                                                          END
                                                        END
                                                      END
                                                    END
                                                  END
                                                END
                                              END
                                            END
                                          END
                                        END
                                      END
                                    END
                                  END
                                END
                              END
                            END
                          END
                        END
                      END
                    END
                  END
                END
              END
            END
          END
        END
      END
    END
  END
END
