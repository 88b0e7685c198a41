"""`robolang controller`: a process that owns the (simulated) arm and runs programs on its own.

Clients submit, watch and command it over newline-delimited JSON on TCP (docs/protocol.md).
Owns, one module per job: `protocol` (framing, validation), `arm` (the arm interface and
IdealArm), `trajectory` (a plan as time-queryable pieces), `scaling` (the accel-limited speed
ramp for pause/stop), `stream` (sequence numbers and fan-out), `log` (the SQLite journal),
`runner` (the real-time loop), `connection` and `server` (the network side), `app` (wiring),
`client`.

May import: kinematics, lang, runtime (the core: the motion layer, ArmState), runtime.interpreter, runtime.sim (the simulated
arm it drives). Not cli, lsp or panel: they are its clients.
"""
