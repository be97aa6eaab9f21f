// Generates what the viewer builds from and is not committed: the protobuf code for
// ../proto/semap.proto (static code: no eval, which the page's CSP forbids) and the Draco
// decoder's wasm files from three's package (served from the viewer's own origin).
import { execFileSync } from 'node:child_process';
import { copyFileSync, mkdirSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');
const bin = join(web, 'node_modules', '.bin');
const generated = join(web, 'src', 'generated');
mkdirSync(generated, { recursive: true });
const js = join(generated, 'semap.js');
execFileSync(join(bin, 'pbjs'), ['-t', 'static-module', '-w', 'es6', '--no-verify', '--no-convert',
  '--no-delimited', '--no-service', '-o', js, join(web, '..', 'proto', 'semap.proto')], { stdio: 'inherit' });
execFileSync(join(bin, 'pbts'), ['-o', join(generated, 'semap.d.ts'), js], { stdio: 'inherit' });

const draco = join(web, 'public', 'draco');
mkdirSync(draco, { recursive: true });
for (const file of ['draco_wasm_wrapper.js', 'draco_decoder.wasm'])
  copyFileSync(join(web, 'node_modules', 'three', 'examples', 'jsm', 'libs', 'draco', file), join(draco, file));
