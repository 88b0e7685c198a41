"""`robolang controller`: a process that owns the (simulated) arm and runs programs on its own.

Clients submit, watch and command it over newline-delimited JSON on TCP (docs/protocol.md).
Modules, one job each: `protocol` (framing, validation), `arm` (the arm interface and IdealArm),
`trajectory` (a plan as time-queryable pieces), `scaling` (the accel-limited speed ramp for
pause/stop), `stream` (sequence numbers and fan-out), `log` (the SQLite journal), `runner` (the
real-time loop), `connection` and `server` (the network side), `app` (wiring), `client`.
"""
