"""The check under its older name: runtime.motion.check is the one pipeline (re-exported here)."""

from __future__ import annotations

from runtime.motion.check import Checked, check_compiled, check_file, check_source

__all__ = ["Checked", "check_compiled", "check_file", "check_source"]
