// The VS Code client: starts `robolang lsp` (over stdio) for robolang documents and marks
// .robot files as robolang only when their content says so (see detect.js, README).
"use strict";

const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");
const { isRobolang } = require("./detect");

let client;

function settings() {
  return vscode.workspace.getConfiguration("robolang");
}

function matchesPatterns(document) {
  const patterns = settings().get("filePatterns", []);
  return patterns.some((pattern) => vscode.languages.match({ pattern }, document) > 0);
}

async function classify(document) {
  if (document.languageId === "robolang" || !document.fileName.toLowerCase().endsWith(".robot")) {
    return;
  }
  const mode = settings().get("detect", "content");
  const wanted = mode === "always" || matchesPatterns(document) ||
    (mode === "content" && isRobolang(document.getText()));
  if (wanted) {
    await vscode.languages.setTextDocumentLanguage(document, "robolang");
  }
}

function activate(context) {
  const [command, ...args] = settings().get("command", ["robolang", "lsp"]);
  client = new LanguageClient(
    "robolang", "robolang",
    { command, args },
    {
      documentSelector: [{ language: "robolang" }],
      initializationOptions: { motionDelay: settings().get("motionDelay", 0.4) },
    });
  client.start();
  context.subscriptions.push(vscode.workspace.onDidOpenTextDocument(classify));
  vscode.workspace.textDocuments.forEach(classify);
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
