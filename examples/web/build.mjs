// Builds the page into dist/: src/main.ts bundled by esbuild (zenoh-ts included) and the static files.
//
// zenoh-ts imports its key-expression code as a WebAssembly module the way wasm-bindgen's "bundler"
// output does (`import * as wasm from "./x_bg.wasm"`), which esbuild has no loader for. The plugin
// below turns such an import into a small ES module: the .wasm bytes inline, instantiated with the
// modules it imports, its exports re-exported by name (listed here, at build time).
import { build } from "esbuild";
import { cpSync, mkdirSync, readFileSync } from "node:fs";
import path from "node:path";

const wasmAsModule = {
  name: "wasm-esm",
  setup(builder) {
    builder.onResolve({ filter: /\.wasm$/ }, (args) => ({
      path: path.resolve(args.resolveDir, args.path),
      namespace: "wasm-esm",
    }));
    builder.onLoad({ filter: /.*/, namespace: "wasm-esm" }, (args) => {
      const bytes = readFileSync(args.path);
      const compiled = new WebAssembly.Module(bytes);
      const sources = [...new Set(WebAssembly.Module.imports(compiled).map((entry) => entry.module))];
      const lines = sources.map((source, k) => `import * as imported${k} from ${JSON.stringify(source)};`);
      const imports = sources.map((source, k) => `${JSON.stringify(source)}: imported${k}`).join(", ");
      lines.push(
        `const bytes = Uint8Array.from(atob(${JSON.stringify(bytes.toString("base64"))}), (c) => c.charCodeAt(0));`,
        `const { instance } = await WebAssembly.instantiate(bytes, { ${imports} });`,
        ...WebAssembly.Module.exports(compiled).map(({ name }) => `export const ${name} = instance.exports.${name};`),
      );
      return { contents: lines.join("\n"), loader: "js", resolveDir: path.dirname(args.path) };
    });
  },
};

mkdirSync("dist", { recursive: true });
await build({
  entryPoints: ["src/main.ts"],
  bundle: true,
  format: "esm",
  target: "es2022",
  minify: true,
  sourcemap: true,
  outfile: "dist/main.js",
  logLevel: "warning",
  plugins: [wasmAsModule],
});
cpSync("static", "dist", { recursive: true });
console.log("built dist/ (index.html, style.css, main.js)");
