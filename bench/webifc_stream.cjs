#!/usr/bin/env node
// Streams every mesh of an IFC file with web-ifc (the web viewer's loader, in node) and
// prints one JSON object: elements streamed, triangles, and per element (GlobalId) its
// IFC class, triangle count and bounding box in the model's coordinates (Z up, metres),
// so a test can compare what web-ifc places with what IfcOpenShell places.
//
//   node bench/webifc_stream.cjs MODEL.ifc [WEB_IFC_DIR]
//
// WEB_IFC_DIR defaults to src/bridgetwin/web/vendor/node_modules/web-ifc (the bootstrap
// installs it there with `npm ci`).
"use strict";
const fs = require("fs");
const path = require("path");

async function main() {
  const [source, given] = process.argv.slice(2);
  if (!source) {
    process.stderr.write("usage: node webifc_stream.cjs MODEL.ifc [WEB_IFC_DIR]\n");
    process.exit(2);
  }
  const dir = path.resolve(given || path.join(__dirname, "..", "src", "bridgetwin", "web", "vendor", "node_modules", "web-ifc"));
  const WebIFC = require(path.join(dir, "web-ifc-api-node.js"));
  const api = new WebIFC.IfcAPI();
  api.SetWasmPath(dir + path.sep, true);
  await api.Init();
  const started = process.hrtime.bigint();
  const modelID = api.OpenModel(new Uint8Array(fs.readFileSync(source)), { COORDINATE_TO_ORIGIN: false });
  const elements = {};
  let triangles = 0;
  let streamed = 0;
  api.StreamAllMeshes(modelID, (mesh) => {
    streamed += 1;
    const line = api.GetLine(modelID, mesh.expressID);
    const guid = line && line.GlobalId ? line.GlobalId.value : String(mesh.expressID);
    const low = [Infinity, Infinity, Infinity];
    const high = [-Infinity, -Infinity, -Infinity];
    let count = 0;
    for (let i = 0; i < mesh.geometries.size(); i++) {
      const placed = mesh.geometries.get(i);
      const geometry = api.GetGeometry(modelID, placed.geometryExpressID);
      const vertices = api.GetVertexArray(geometry.GetVertexData(), geometry.GetVertexDataSize());
      const indices = api.GetIndexArray(geometry.GetIndexData(), geometry.GetIndexDataSize());
      const m = placed.flatTransformation; // column-major 4x4, web-ifc's Y-up frame
      for (let v = 0; v < vertices.length; v += 6) {
        const x = vertices[v], y = vertices[v + 1], z = vertices[v + 2];
        const wx = m[0] * x + m[4] * y + m[8] * z + m[12];
        const wy = m[1] * x + m[5] * y + m[9] * z + m[13];
        const wz = m[2] * x + m[6] * y + m[10] * z + m[14];
        const p = [wx, -wz, wy]; // back to IFC's Z up
        for (let k = 0; k < 3; k++) {
          low[k] = Math.min(low[k], p[k]);
          high[k] = Math.max(high[k], p[k]);
        }
      }
      count += indices.length / 3;
      geometry.delete();
    }
    triangles += count;
    elements[guid] = { type: api.GetNameFromTypeCode(api.GetLineType(modelID, mesh.expressID)), triangles: count, low, high };
  });
  const seconds = Number(process.hrtime.bigint() - started) / 1e9;
  api.CloseModel(modelID);
  process.stdout.write(JSON.stringify({ file: path.basename(source), elements: streamed, triangles, seconds, by_element: elements }) + "\n");
}

main().catch((error) => {
  process.stderr.write(`webifc_stream: ${error && error.message ? error.message : error}\n`);
  process.exit(1);
});
