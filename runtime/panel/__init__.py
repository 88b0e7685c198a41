"""The operator panel: a web page onto the controller, served by a small async web server.

The panel is just another client of the controller (docs/protocol.md): closing the browser or
stopping the panel never stops a program. Heavy imports (Starlette, uvicorn) live in `app`.

Owns: the web page, its server, and the page's model of a run.
May import: kinematics, lang, runtime (the core), runtime.interpreter, runtime.controller (its client and protocol).
"""
