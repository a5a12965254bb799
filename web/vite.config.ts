import { defineConfig } from "vitest/config";

// The built page ships inside the Python package (src/toposlice/web/static), served by
// toposlice.web.server under a strict Content-Security-Policy: no inline script, so no
// module-preload polyfill.
export default defineConfig({
  root: ".",
  base: "/",
  build: {
    outDir: "../src/toposlice/web/static",
    emptyOutDir: true,
    modulePreload: { polyfill: false },
    chunkSizeWarningLimit: 1000,
    sourcemap: false,
  },
  test: {
    include: ["tests/**/*.test.ts"],
    environment: "node",
  },
});
