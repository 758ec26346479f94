// What the dashboard's node tests share: a temporary folder, TAP-like checks, child processes
// with their logs in that folder, waiting for a port file, a time limit, and the cleanup that
// waits for the children and prints their logs (and keeps the folder) after a failure.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

// Whether a child has not ended yet (one killed by a signal has exitCode null but a signalCode).
export function running(child) {
  return child.exitCode === null && child.signalCode === null;
}

// One HTTP(S) request through `mod` (node:http or node:https); resolves with the status, the
// headers and the body as text. `timeout` (ms) defaults to 30 s.
export function request(mod, options, body) {
  return new Promise((resolve, reject) => {
    const req = mod.request({ timeout: 30000, ...options }, (res) => {
      let data = '';
      res.on('data', (d) => { data += d; });
      res.on('end', () => resolve({ status: res.statusCode, headers: res.headers, body: data }));
    });
    req.on('error', reject);
    req.on('timeout', () => req.destroy(new Error('timed out')));
    if (body) req.write(body);
    req.end();
  });
}

// The example tenants' tokens (deploy/tenants.example.tokens.txt), by "tenant/role".
export function exampleTokens(source) {
  const tokens = {};
  for (const f of fs.readFileSync(path.join(source, 'deploy/tenants.example.tokens.txt'), 'utf8').split('\n')
    .map((l) => l.trim().split(/\s+/)).filter((f) => f.length === 3 && !f[0].startsWith('#'))) {
    tokens[`${f[0]}/${f[1]}`] = f[2];
  }
  return tokens;
}

export function makeHarness(prefix) {
  const tmp = fs.mkdtempSync(path.join(os.tmpdir(), prefix));
  const children = [];
  let failures = 0, passes = 0;

  function check(name, ok, detail = '') {
    console.log(`${ok ? 'ok' : 'not ok'} - ${name}${ok ? '' : ` ${detail}`}`);
    if (ok) passes++; else failures++;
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
      if (!running(child)) break;
      await new Promise((r) => setTimeout(r, 100));
    }
    throw new Error(`${name} did not start:\n${fs.readFileSync(path.join(tmp, `${name}.log`), 'utf8')}`);
  }

  function stopChildren() {
    for (const c of children) if (running(c)) c.kill('SIGTERM');
  }

  // Runs `main` (failing if it takes longer than timeoutMs), then stops the children and waits
  // for them. On a failure it prints their logs and keeps the folder (named on the output);
  // otherwise it removes it. Exits 0 or 1 after a count of the checks.
  async function run(main, { timeoutMs = 300000 } = {}) {
    const timer = setTimeout(() => {
      console.log(`not ok - the test finished within ${timeoutMs / 1000} s (kept ${tmp})`);
      stopChildren();
      process.exit(1);
    }, timeoutMs);
    try {
      await main();
    } catch (e) {
      failures++;
      console.log(`not ok - ${e.stack || e}`);
    } finally {
      clearTimeout(timer);
      stopChildren();
      await Promise.all(children.map((c) => (running(c) ? new Promise((r) => c.once('exit', r)) : null)));
      if (failures) {
        for (const f of fs.readdirSync(tmp).filter((n) => n.endsWith('.log'))) {
          console.log(`--- ${f}\n${fs.readFileSync(path.join(tmp, f), 'utf8')}`);
        }
        console.log(`# kept ${tmp}`);
      } else {
        fs.rmSync(tmp, { recursive: true, force: true });
      }
      console.log(`${passes} passed, ${failures} failed`);
      process.exit(failures ? 1 : 0);
    }
  }

  return { tmp, check, start, waitForFile, run };
}
