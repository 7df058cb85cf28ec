// The defect viewer: the IFC model (web-ifc + three.js) with its defects as discs coloured
// by severity. Click a defect: its documents (filterable); click an element: its defects
// and properties; as an inspector, place a new defect by clicking the model surface.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";
import * as WebIFC from "web-ifc";

const $ = (id) => document.getElementById(id);
const state = { me: null, frame: null, toLocal: null, defects: new Map(), elementMeshes: [], discs: [],
                severities: {}, types: [], placing: false, selected: null, pending: null };
// Exposed for tests and the benchmark: readiness, timings, and where things are on screen.
const api = window.bridgetwin = { ready: null, firstRenderMs: null, modelLoadedMs: null };

async function request(path, options = {}) {
  const response = await fetch(path, { credentials: "same-origin", ...options });
  const isJson = (response.headers.get("content-type") || "").includes("json");
  const body = isJson ? await response.json() : await response.arrayBuffer();
  if (!response.ok) throw new Error((body && body.detail) || response.statusText);
  return body;
}
function message(text, isError = false) {
  $("message").textContent = text;
  $("message").className = isError ? "error" : "";
}

// --- login -----------------------------------------------------------------------------
$("login-form").addEventListener("submit", async (event) => {
  event.preventDefault();
  try {
    await request("/api/login", { method: "POST", headers: { "content-type": "application/json" },
      body: JSON.stringify({ name: $("login-name").value, password: $("login-password").value }) });
    await start();
  } catch (error) { $("login-error").textContent = error.message; }
});
$("logout-button").addEventListener("click", async () => {
  await request("/api/logout", { method: "POST" });
  location.reload();
});

// --- frames: project CRS (metres, e.g. LV95) <-> IFC local <-> viewer (web-ifc is Y-up) --
const localToViewer = new THREE.Matrix4().set(1, 0, 0, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1);
const viewerToLocal = localToViewer.clone().invert();
function projectToViewer(p) {
  return new THREE.Vector3(...p).applyMatrix4(state.toLocal).applyMatrix4(localToViewer);
}
function viewerToProject(v) {
  return v.clone().applyMatrix4(viewerToLocal).applyMatrix4(state.frame).toArray();
}
function directionToViewer(n) {
  const m = new THREE.Matrix3().setFromMatrix4(new THREE.Matrix4().multiplyMatrices(localToViewer, state.toLocal));
  return new THREE.Vector3(...n).applyMatrix3(m).normalize();
}
function directionToProject(v) {
  const m = new THREE.Matrix3().setFromMatrix4(new THREE.Matrix4().multiplyMatrices(state.frame, viewerToLocal));
  return v.clone().applyMatrix3(m).normalize().toArray();
}

// --- scene -----------------------------------------------------------------------------
const canvas = $("canvas");
const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
const scene = new THREE.Scene();
scene.background = new THREE.Color(0xdde3ea);
const camera = new THREE.PerspectiveCamera(45, 1, 0.1, 5000);
const controls = new OrbitControls(camera, canvas);
scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.2));
const sun = new THREE.DirectionalLight(0xffffff, 1.2);
sun.position.set(50, 100, 30);
scene.add(sun);
const modelGroup = new THREE.Group();
const defectGroup = new THREE.Group();
scene.add(modelGroup, defectGroup);
let renderQueued = false;
function render() {
  if (renderQueued) return;
  renderQueued = true;
  requestAnimationFrame(() => {
    renderQueued = false;
    resize();
    renderer.render(scene, camera);
    if (api.firstRenderMs === null && modelGroup.children.length) api.firstRenderMs = performance.now();
  });
}
function resize() {
  const { clientWidth: w, clientHeight: h } = canvas;
  if (canvas.width !== w || canvas.height !== h) {
    renderer.setSize(w, h, false);
    camera.aspect = w / Math.max(h, 1);
    camera.updateProjectionMatrix();
  }
}
controls.addEventListener("change", render);
window.addEventListener("resize", render);

async function loadModel() {
  const ifc = new WebIFC.IfcAPI();
  ifc.SetWasmPath("/vendor/web-ifc/", true);
  await ifc.Init(undefined, true);
  const data = new Uint8Array(await request("/api/model"));
  const modelID = ifc.OpenModel(data, { COORDINATE_TO_ORIGIN: false });
  const materials = new Map();
  ifc.StreamAllMeshes(modelID, (mesh) => {
    const line = ifc.GetLine(modelID, mesh.expressID);
    const guid = line && line.GlobalId ? line.GlobalId.value : null;
    const type = ifc.GetNameFromTypeCode(ifc.GetLineType(modelID, mesh.expressID));
    if (type && type.toUpperCase().endsWith("FEATURE")) return; // defects are drawn from the database
    for (let i = 0; i < mesh.geometries.size(); i++) {
      const placed = mesh.geometries.get(i);
      const geometry = ifc.GetGeometry(modelID, placed.geometryExpressID);
      const vertices = ifc.GetVertexArray(geometry.GetVertexData(), geometry.GetVertexDataSize());
      const indices = ifc.GetIndexArray(geometry.GetIndexData(), geometry.GetIndexDataSize());
      const buffer = new THREE.InterleavedBuffer(new Float32Array(vertices), 6);
      const shape = new THREE.BufferGeometry();
      shape.setAttribute("position", new THREE.InterleavedBufferAttribute(buffer, 3, 0));
      shape.setAttribute("normal", new THREE.InterleavedBufferAttribute(buffer, 3, 3));
      shape.setIndex(new THREE.BufferAttribute(new Uint32Array(indices), 1));
      const c = placed.color;
      const key = `${c.x},${c.y},${c.z},${c.w}`;
      if (!materials.has(key)) {
        materials.set(key, new THREE.MeshLambertMaterial({ color: new THREE.Color(c.x, c.y, c.z), side: THREE.DoubleSide,
          transparent: c.w < 1, opacity: c.w }));
      }
      const object = new THREE.Mesh(shape, materials.get(key));
      object.matrixAutoUpdate = false;
      object.matrix.fromArray(placed.flatTransformation);
      object.userData = { guid, kind: "element" };
      modelGroup.add(object);
      state.elementMeshes.push(object);
      geometry.delete();
    }
  });
  ifc.CloseModel(modelID);
  api.modelLoadedMs = performance.now();
  modelGroup.updateMatrixWorld(true);
  const box = new THREE.Box3().setFromObject(modelGroup);
  const centre = box.getCenter(new THREE.Vector3());
  const size = box.getSize(new THREE.Vector3()).length();
  camera.near = size / 1000; camera.far = size * 10;
  camera.position.copy(centre).add(new THREE.Vector3(0.6, 0.5, 0.8).multiplyScalar(size * 0.8));
  camera.updateProjectionMatrix();
  controls.target.copy(centre);
  controls.update();
  api.modelBox = { min: box.min.toArray(), max: box.max.toArray() };
  $("status").textContent = `${state.elementMeshes.length} element bodies`;
}

// --- defects ---------------------------------------------------------------------------
function discFor(defect) {
  const colour = state.severities[defect.severity].colour;
  const radius = defect.radius;
  const geometry = new THREE.CylinderGeometry(radius, radius, Math.max(0.01, radius * 0.08), 32);
  const material = new THREE.MeshLambertMaterial({ color: new THREE.Color(...colour), depthTest: true });
  const disc = new THREE.Mesh(geometry, material);
  const normal = directionToViewer(defect.normal);
  disc.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), normal);
  disc.position.copy(projectToViewer(defect.position)).addScaledVector(normal, Math.max(0.005, radius * 0.04));
  disc.userData = { guid: defect.guid, kind: "defect" };
  return disc;
}
function showDefect(defect) {
  const old = state.discs.find((d) => d.userData.guid === defect.guid);
  if (old) { defectGroup.remove(old); state.discs.splice(state.discs.indexOf(old), 1); }
  const disc = discFor(defect);
  defectGroup.add(disc);
  state.discs.push(disc);
  state.defects.set(defect.guid, defect);
}
async function loadDefects() {
  for (const defect of await request("/api/defects")) showDefect(defect);
  render();
}

// --- picking ---------------------------------------------------------------------------
const raycaster = new THREE.Raycaster();
function pick(clientX, clientY, objects) {
  const rect = canvas.getBoundingClientRect();
  const ndc = new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
  raycaster.setFromCamera(ndc, camera);
  return raycaster.intersectObjects(objects, false)[0] || null;
}
let down = null;
canvas.addEventListener("pointerdown", (e) => { down = [e.clientX, e.clientY]; });
canvas.addEventListener("pointerup", async (e) => {
  if (!down || Math.hypot(e.clientX - down[0], e.clientY - down[1]) > 4) return; // a drag, not a click
  const hit = pick(e.clientX, e.clientY, [...state.discs, ...state.elementMeshes]);
  if (!hit) return;
  if (state.placing && hit.object.userData.kind === "element") return startNewDefect(hit);
  if (hit.object.userData.kind === "defect") return selectDefect(hit.object.userData.guid);
  return selectElement(hit.object.userData.guid);
});
function screenOf(vector) {
  const rect = canvas.getBoundingClientRect();
  const p = vector.clone().project(camera);
  return { x: rect.left + (p.x + 1) / 2 * rect.width, y: rect.top + (1 - p.y) / 2 * rect.height };
}
api.screenPositionOfDefect = (guid) => {
  const disc = state.discs.find((d) => d.userData.guid === guid);
  return disc ? screenOf(disc.getWorldPosition(new THREE.Vector3())) : null;
};
// A screen point whose first hit is the element `guid` (not a defect): scans a grid.
api.screenPointOnElement = (guid) => {
  const rect = canvas.getBoundingClientRect();
  for (let fy = 0.1; fy < 0.95; fy += 0.04) {
    for (let fx = 0.1; fx < 0.95; fx += 0.04) {
      const x = rect.left + fx * rect.width, y = rect.top + fy * rect.height;
      const hit = pick(x, y, [...state.discs, ...state.elementMeshes]);
      if (hit && hit.object.userData.kind === "element" && hit.object.userData.guid === guid) return { x, y };
    }
  }
  return null;
};
// Look at a project-CRS point from `distance` metres along a project-CRS direction.
api.lookAt = (point, direction, distance = 15) => {
  const target = projectToViewer(point);
  controls.target.copy(target);
  camera.position.copy(target).addScaledVector(directionToViewer(direction), distance);
  camera.updateProjectionMatrix();
  controls.update();
  render();
};
api.rendered = () => new Promise((resolve) => requestAnimationFrame(() => requestAnimationFrame(resolve)));

// --- panels ----------------------------------------------------------------------------
function show(panel) {
  for (const id of ["element-panel", "defect-panel", "new-defect-panel", "users-panel"]) $(id).hidden = id !== panel;
}
function details(target, rows) {
  target.replaceChildren(...rows.flatMap(([k, v]) => {
    const dt = document.createElement("dt"); dt.textContent = k;
    const dd = document.createElement("dd"); dd.textContent = v ?? "";
    return [dt, dd];
  }));
}
async function selectElement(guid) {
  if (!guid) return;
  try {
    const element = await request(`/api/elements/${encodeURIComponent(guid)}`);
    state.selected = { kind: "element", guid };
    $("element-name").textContent = element.name || guid;
    $("element-class").textContent = `${element.class} · ${guid}`;
    const list = $("element-defects");
    list.replaceChildren(...element.defects.map((d) => {
      const li = document.createElement("li");
      const a = document.createElement("a");
      a.href = "#"; a.textContent = `${d.type} (${d.severity}, grade ${d.grade}, ${d.status})`;
      a.className = `sev-${d.severity}`; a.dataset.guid = d.guid;
      a.addEventListener("click", (e) => { e.preventDefault(); selectDefect(d.guid); });
      li.append(a);
      return li;
    }));
    if (!element.defects.length) list.textContent = "none";
    const props = $("element-properties");
    props.replaceChildren(...Object.entries(element.properties).map(([name, values]) => {
      const box = document.createElement("div");
      const h = document.createElement("h4"); h.textContent = name;
      const dl = document.createElement("dl");
      details(dl, Object.entries(values).map(([k, v]) => [k, typeof v === "object" ? JSON.stringify(v) : String(v)]));
      box.append(h, dl);
      return box;
    }));
    show("element-panel");
    message("");
  } catch (error) { message(error.message, true); }
}
async function selectDefect(guid) {
  const defect = state.defects.get(guid);
  state.selected = { kind: "defect", guid };
  $("defect-title").textContent = `${defect.type} ${guid.slice(0, 8)}`;
  $("defect-panel").dataset.guid = guid;
  details($("defect-details"), [["type", defect.type], ["severity", `${defect.severity} (grade ${defect.grade})`],
    ["status", defect.status], ["radius", `${defect.radius} m`], ["element", defect.element],
    ["created", defect.created], ["modified", defect.modified], ["version", defect.version], ["notes", defect.notes]]);
  $("doc-filter").reset();
  const inspector = state.me.role === "inspector";
  $("upload-form").hidden = !inspector;
  $("edit-form").hidden = !inspector;
  $("edit-status").value = defect.status;
  $("edit-severity").value = defect.severity;
  $("edit-notes").value = defect.notes;
  show("defect-panel");
  await loadDocuments();
}
async function loadDocuments() {
  const guid = $("defect-panel").dataset.guid;
  const query = new URLSearchParams();
  for (const [key, value] of new FormData($("doc-filter"))) if (value) query.set(key, value);
  try {
    const documents = await request(`/api/defects/${guid}/documents?${query}`);
    const body = $("documents").tBodies[0];
    body.replaceChildren(...documents.map((d) => {
      const tr = document.createElement("tr");
      tr.dataset.guid = d.guid;
      for (const value of [d.type, d.title, d.version, d.created.slice(0, 16), d.modified.slice(0, 16)]) {
        const td = document.createElement("td"); td.textContent = value; tr.append(td);
      }
      const td = document.createElement("td");
      const open = document.createElement("a");
      open.href = `/api/documents/${d.guid}/file`; open.target = "_blank"; open.rel = "noopener"; open.textContent = "open";
      const download = document.createElement("a");
      download.href = `/api/documents/${d.guid}/file?download=true`; download.textContent = "download";
      download.setAttribute("download", d.versions[d.versions.length - 1].filename);
      td.append(open, " ", download);
      tr.append(td);
      return tr;
    }));
    const target = $("upload-document");
    target.replaceChildren(new Option("a new document", ""),
      ...documents.map((d) => new Option(`new version of ${d.title} (v${d.version})`, d.guid)));
    message(`${documents.length} documents`);
  } catch (error) { message(error.message, true); }
}
$("doc-filter").addEventListener("submit", (e) => { e.preventDefault(); loadDocuments(); });
async function upload(guid, file, type, documentGuid = "") {
  const form = new FormData();
  form.append("file", file);
  form.append("type", type);
  if (documentGuid) form.append("document", documentGuid);
  return request(`/api/defects/${guid}/documents`, { method: "POST", body: form });
}
$("upload-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  try {
    await upload($("defect-panel").dataset.guid, $("upload-file").files[0], $("upload-type").value,
                 $("upload-document").value);
    $("upload-form").reset();
    await loadDocuments();
  } catch (error) { message(error.message, true); }
});

$("edit-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  const guid = $("defect-panel").dataset.guid;
  const defect = state.defects.get(guid);
  const changes = {};
  for (const key of ["status", "severity", "notes"]) {
    const value = $(`edit-${key}`).value;
    if (value !== defect[key]) changes[key] = value;
  }
  try {
    const updated = await request(`/api/defects/${guid}`, { method: "PATCH", headers: { "content-type": "application/json" },
      body: JSON.stringify({ version: defect.version, changes }) });
    showDefect(updated);
    render();
    await selectDefect(guid);
    message(`defect saved, version ${updated.version}`);
  } catch (error) { message(error.message, true); }
});

// --- users and schema (database manager) -----------------------------------------------
async function showUsers() {
  try {
    const [users, schema] = await Promise.all([request("/api/users"), request("/api/schema")]);
    $("users").tBodies[0].replaceChildren(...users.map((u) => {
      const tr = document.createElement("tr");
      for (const value of [u.name, u.role]) { const td = document.createElement("td"); td.textContent = value; tr.append(td); }
      return tr;
    }));
    $("schema-state").textContent = schema.current ? "the database is at the newest schema" : "the database needs an upgrade";
    show("users-panel");
  } catch (error) { message(error.message, true); }
}
$("users-button").addEventListener("click", showUsers);
$("user-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  try {
    await request("/api/users", { method: "POST", headers: { "content-type": "application/json" },
      body: JSON.stringify({ name: $("user-name").value, password: $("user-password").value, role: $("user-role").value }) });
    $("user-form").reset();
    await showUsers();
    message("user saved");
  } catch (error) { message(error.message, true); }
});
$("schema-upgrade").addEventListener("click", async () => {
  try { await request("/api/schema/upgrade", { method: "POST" }); await showUsers(); }
  catch (error) { message(error.message, true); }
});

// --- placing a defect (inspectors) -----------------------------------------------------
$("place-button").addEventListener("click", () => {
  state.placing = !state.placing;
  $("viewer").classList.toggle("placing", state.placing);
  $("place-button").textContent = state.placing ? "Click the model…" : "Place defect";
});
function startNewDefect(hit) {
  const normal = hit.face.normal.clone().transformDirection(hit.object.matrixWorld);
  state.pending = { element: hit.object.userData.guid, position: viewerToProject(hit.point),
                    normal: directionToProject(normal) };
  $("new-defect-where").textContent = `on ${hit.object.userData.guid} at ${state.pending.position.map((v) => v.toFixed(2)).join(", ")}`;
  show("new-defect-panel");
}
$("new-cancel").addEventListener("click", () => show(null));
$("new-defect-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  try {
    const defect = await request("/api/defects", { method: "POST", headers: { "content-type": "application/json" },
      body: JSON.stringify({ ...state.pending, type: $("new-type").value, severity: $("new-severity").value,
                             radius: parseFloat($("new-radius").value), notes: $("new-notes").value }) });
    const photo = $("new-photo").files[0];
    if (photo) await upload(defect.guid, photo, "photo");
    showDefect(defect);
    render();
    state.placing = false;
    $("viewer").classList.remove("placing");
    $("place-button").textContent = "Place defect";
    $("new-defect-form").reset();
    await selectDefect(defect.guid);
    message(`defect ${defect.guid} saved`);
  } catch (error) { message(error.message, true); }
});

// --- start -----------------------------------------------------------------------------
async function start() {
  state.me = await request("/api/me");
  $("login").hidden = true;
  $("app").hidden = false;
  $("who").textContent = `${state.me.name} (${state.me.role})`;
  $("place-button").hidden = state.me.role !== "inspector";
  $("users-button").hidden = state.me.role !== "manager";
  const [frame, catalogue] = await Promise.all([request("/api/frame"), request("/api/catalogue")]);
  state.frame = new THREE.Matrix4().set(...frame.local_to_project.flat());
  $("bridge-name").textContent = frame.bridge;
  state.toLocal = state.frame.clone().invert();
  state.severities = catalogue.severities;
  state.types = catalogue.types;
  $("new-type").replaceChildren(...catalogue.types.map((t) => new Option(t.label, t.key)));
  resize();
  await loadModel();
  await loadDefects();
  render();
  await api.rendered();
  api.loaded = true;
}
api.ready = (async () => {
  try { await request("/api/me"); } catch { return false; }
  await start();
  return true;
})();
