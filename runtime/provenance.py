"""Where every instruction came from (file and line), in the array form the exports use.

Files are numbered in the program's order (the main script first), so a setpoint's source is
`files[file[k]]:line[k]`; a line number alone is ambiguous once a script INCLUDEs another.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class Provenance:
    files: tuple[str, ...]  # every file, the main script first
    file: np.ndarray  # (instructions,) int: index into `files`
    line: np.ndarray  # (instructions,) int

    def of(self, instruction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(file index, line) of each sample, given its instruction index (-1: none)."""
        index = np.maximum(instruction, 0)
        return self.file[index], self.line[index]


def provenance(program) -> Provenance:
    files = list(program.files)
    for instruction in program.instructions:  # a file the program list missed still gets a number
        if instruction.origin.span.file not in files:
            files.append(instruction.origin.span.file)
    number = {name: k for k, name in enumerate(files)}
    spans = [i.origin.span for i in program.instructions]
    return Provenance(tuple(files) or ("",),
                      np.array([number[s.file] for s in spans] or [0], dtype=np.int32),
                      np.array([s.line for s in spans] or [0], dtype=np.int64))
