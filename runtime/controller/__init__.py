"""`robolang controller`: a process that owns the (simulated) arm and runs programs on its own.

Clients submit, watch and command it over newline-delimited JSON on TCP (docs/protocol.md).
Owns, one module per job: `protocol` (framing, validation), `arm` (the arm interface and
IdealArm), `trajectory` (a plan as time-queryable pieces), `scaling` (the accel-limited speed
ramp for pause/stop), `stream` (sequence numbers and fan-out), `log` (the SQLite journal),
`runner` (the real-time loop), `sched` (its scheduling class), `server` (the loop process's
side of the network: the front's life and the requests it forwards), `channel` (the socket
pair between the two processes), `front` and `connection` (the front process: sockets,
tokens, limits, fan-out), `app` (wiring), `client`.

May import: kinematics, lang, runtime (the core: the motion layer, ArmState), runtime.interpreter, runtime.sim (the simulated
arm it drives). Not cli, lsp or panel: they are its clients.
"""
