// Vitest global setup: a real API (`demdoe serve`) on a throwaway SQLite database and a key
// for it, so the client tests talk to the service itself. Python is $DEMDOE_PYTHON, else
// the repository's .venv, else python3.
import { type ChildProcess, execFileSync, spawn } from "node:child_process";
import { existsSync, mkdtempSync, rmSync } from "node:fs";
import { createServer } from "node:net";
import { tmpdir } from "node:os";
import { join, resolve } from "node:path";
import type { TestProject } from "vitest/node";

declare module "vitest" {
  export interface ProvidedContext {
    apiUrl: string;
    apiKey: string;
    adminKey: string;
  }
}

const repo = resolve(__dirname, "../..");

function python(): string {
  if (process.env.DEMDOE_PYTHON) return process.env.DEMDOE_PYTHON;
  const venv = join(repo, ".venv/bin/python");
  return existsSync(venv) ? venv : "python3";
}

function freePort(): Promise<number> {
  return new Promise((ok, fail) => {
    const s = createServer();
    s.listen(0, "127.0.0.1", () => {
      const port = (s.address() as { port: number }).port;
      s.close(() => ok(port));
    });
    s.on("error", fail);
  });
}

let server: ChildProcess | null = null;
let dir = "";

export async function setup(project: TestProject) {
  dir = mkdtempSync(join(tmpdir(), "demdoe-vitest-"));
  const env = {
    ...process.env,
    PYTHONPATH: repo,
    DEMDOE_DATABASE_URL: `sqlite:///${join(dir, "demdoe.db")}`,
    DEMDOE_RUNS_ROOT: join(dir, "runs"),
    DEMDOE_QUEUE_PREFIX: `vitest${process.pid}`,
    DEMDOE_REQUIRE_SOLVER: "0",
  };
  const key = execFileSync(python(), ["-m", "api.cli", "apikey", "create", "--owner", "vitest"], { cwd: repo, env, encoding: "utf8" }).trim();
  // an admin's key (the API keys page shows an admin every key and lets it pick role and owner)
  const adminKey = execFileSync(python(), ["-m", "api.cli", "apikey", "create", "--owner", "vitest-admin", "--role", "admin"], { cwd: repo, env, encoding: "utf8" }).trim();
  const port = await freePort();
  server = spawn(python(), ["-m", "api.cli", "serve", "--port", String(port), "--log-level", "warning"], { cwd: repo, env, stdio: "inherit" });
  const url = `http://127.0.0.1:${port}`;
  for (let i = 0; i < 240; i++) {
    try {
      if ((await fetch(`${url}/health`)).ok) break;
    } catch {
      /* not up yet */
    }
    if (server.exitCode !== null) throw new Error("demdoe serve exited");
    await new Promise((r) => setTimeout(r, 250));
  }
  project.provide("apiUrl", url);
  project.provide("apiKey", key);
  project.provide("adminKey", adminKey);
}

export async function teardown() {
  server?.kill("SIGTERM");
  if (dir) rmSync(dir, { recursive: true, force: true });
}
