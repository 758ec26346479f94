// The measurement behind docs/dashboard.md#limits: opens N idle TCP connections to a running
// hotfire-dashboard from one loopback address (reopening each one the server closes, with
// REOPEN=1), waits 1 s, then times one `GET /` from 127.0.0.1 (giving up after 15 s) and says how
// many of the idle connections the server had closed.
//
//   node bench/dashboard_idle_flood.mjs PORT N [LOCAL_ADDRESS]     # LOCAL_ADDRESS default 127.0.0.1
//
// Any 127/8 address is loopback on Linux: 127.0.0.2 floods from another "client" than the page.
import http from 'node:http';
import net from 'node:net';

const [port, n, local] = [Number(process.argv[2]), Number(process.argv[3]), process.argv[4] || '127.0.0.1'];
if (!port || !n) { console.error('usage: node dashboard_idle_flood.mjs PORT N [LOCAL_ADDRESS]'); process.exit(2); }
const sockets = [];
let closed = 0, stop = false;
function open() {
  const s = net.connect({ host: '127.0.0.1', port, localAddress: local });
  s.on('error', () => {});
  s.resume();  // read what the server answers, so that its close is seen
  s.on('close', () => { closed++; if (!stop && process.env.REOPEN) open(); });
  sockets.push(s);
}
for (let i = 0; i < n; i++) open();
await new Promise((r) => setTimeout(r, 1000));
const t0 = Date.now();
const result = await new Promise((resolve) => {
  const req = http.get({ host: '127.0.0.1', port, path: '/', timeout: 15000 }, (res) => {
    res.resume();
    res.on('end', () => resolve(`status ${res.statusCode}`));
  });
  req.on('timeout', () => { req.destroy(); resolve('timed out'); });
  req.on('error', (e) => resolve(`error ${e.message}`));
});
console.log(`${n} idle connections from ${local}${process.env.REOPEN ? ' (reopened)' : ''}: GET / -> ${result} ` +
  `after ${Date.now() - t0} ms; the server closed ${closed} idle connections meanwhile`);
stop = true;
for (const s of sockets) s.destroy();
process.exit(0);
