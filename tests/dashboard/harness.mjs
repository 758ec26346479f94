// What the dashboard's node tests share: a temporary folder, TAP-like checks, child processes
// with their logs in that folder, waiting for a port file, and the cleanup that prints the logs
// of a failed run.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

export function makeHarness(prefix) {
  const tmp = fs.mkdtempSync(path.join(os.tmpdir(), prefix));
  const children = [];
  let failures = 0;

  function check(name, ok, detail = '') {
    console.log(`${ok ? 'ok' : 'not ok'} - ${name}${ok ? '' : ` ${detail}`}`);
    if (!ok) failures++;
    return ok;
  }

  // Starts `bin` with its stdout and stderr in <tmp>/<name>.log.
  function start(bin, args, name) {
    const log = fs.openSync(path.join(tmp, `${name}.log`), 'w');
    const child = spawn(bin, args, { stdio: ['ignore', log, log] });
    children.push(child);
    return child;
  }

  // The content of `file` once a started child has written it (up to 60 s: sanitizer builds
  // start slowly); throws with the child's log if it exits first.
  async function waitForFile(file, child, name) {
    for (let i = 0; i < 600; i++) {
      if (fs.existsSync(file) && fs.readFileSync(file, 'utf8').trim()) return fs.readFileSync(file, 'utf8').trim();
      if (child.exitCode !== null) break;
      await new Promise((r) => setTimeout(r, 100));
    }
    throw new Error(`${name} did not start:\n${fs.readFileSync(path.join(tmp, `${name}.log`), 'utf8')}`);
  }

  // Runs `main`, then stops the children, prints their logs if anything failed, removes the
  // folder and exits 0 or 1.
  async function run(main) {
    try {
      await main();
    } catch (e) {
      failures++;
      console.log(`not ok - ${e.stack || e}`);
    } finally {
      for (const c of children) if (c.exitCode === null) c.kill('SIGTERM');
      if (failures) {
        for (const f of fs.readdirSync(tmp).filter((n) => n.endsWith('.log'))) {
          console.log(`--- ${f}\n${fs.readFileSync(path.join(tmp, f), 'utf8')}`);
        }
      }
      fs.rmSync(tmp, { recursive: true, force: true });
      process.exit(failures ? 1 : 0);
    }
  }

  return { tmp, check, start, waitForFile, run };
}
