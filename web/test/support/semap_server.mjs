// A real `semap serve` for the Node tests: started with `args` after `serve`, resolved once it
// prints the port it listens on (`--port 0` picks a free one), stopped with SIGTERM.
import { spawn } from 'node:child_process';

export function startServer(semap, args) {
  const server = spawn(semap, ['serve', ...args], { stdio: ['ignore', 'pipe', 'inherit'] });
  return new Promise((resolve, reject) => {
    let out = '';
    server.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/listening on http:\/\/127\.0\.0\.1:(\d+)\//);
      if (m) resolve({ server, port: Number(m[1]) });
    });
    server.on('exit', (code) => reject(new Error(`server exited with ${code}`)));
  });
}

export async function stopServer(server) {
  const exited = new Promise((r) => server.once('exit', r));
  server.kill('SIGTERM');
  await exited;
}
