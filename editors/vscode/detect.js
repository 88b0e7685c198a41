// Is a .robot file a robolang script? Robot Framework uses .robot too, so the extension never
// claims the extension itself: it reads the first lines. Pure function, tested without VS Code
// (tests/lsp/test_editor_files.py runs it with node).
"use strict";

const MARKER = /^\s*[#;]\s*robolang\b/i;
const ROBOT_FRAMEWORK = /^\s*\*{3}/; // "*** Settings ***", "*** Test Cases ***", ...
const STATEMENT = /^\s*(POS|JPOS|MOVEJ|MOVES|MOVEC|HOME|SPEED|DELAY|OPEN|CLOSE|REPEAT|PROC|CALL|INCLUDE|VAR|FOR|WHILE|IF|ZONE|TOOL|FRAME|INPUT|OUTPUT|SET|WAIT)\b/i;
const LOOKED_AT = 50; // lines

function isRobolang(text) {
  const lines = text.split(/\r?\n/, LOOKED_AT);
  if (lines.length && MARKER.test(lines[0])) {
    return true;
  }
  for (const line of lines) {
    if (ROBOT_FRAMEWORK.test(line)) {
      return false;
    }
    const stripped = line.trim();
    if (stripped === "" || stripped.startsWith("#") || stripped.startsWith(";")) {
      continue;
    }
    return STATEMENT.test(line);
  }
  return false;
}

module.exports = { isRobolang };
