// Builds the viewer into dist/, which `semap serve` serves at `/`. Nothing is loaded from a
// CDN at run time: every dependency is bundled, and the Draco decoder's wasm is copied into
// public/draco by scripts/prepare.mjs.
import { defineConfig } from 'vite';

export default defineConfig({
  base: './',
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    target: 'es2022',
    sourcemap: true,
    // three.js alone is ~600 kB minified; one chunk is fine for a single-page viewer.
    chunkSizeWarningLimit: 1500,
  },
  worker: { format: 'iife' },
  server: {
    // `npm run dev` against a running `semap serve` on the default port.
    proxy: {
      '/api': { target: 'http://127.0.0.1:8080', ws: true },
      '/healthz': 'http://127.0.0.1:8080',
    },
  },
});
