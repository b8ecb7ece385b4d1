// The table of figures: the known headline figures of a result first, then every other
// scalar (nested objects flattened to dotted names, arrays shown by their length).

const PERCENT = (v) => `${(100 * v).toFixed(1)} %`;
const FIXED = (d) => (v) => v.toFixed(d);
const SECONDS = (v) => `${v.toFixed(1)} s`;

// [label, path, format]; a path that is absent in a result is skipped.
const HEADLINE = [
  ["area coverage", "area_coverage", PERCENT],
  ["area coverage", "coverage.area_coverage", PERCENT],
  ["mean emissivity (seen area)", "mean_emissivity", FIXED(3)],
  ["mean emissivity (seen area)", "coverage.mean_emissivity", FIXED(3)],
  ["views", "viewpoints", String],
  ["views", "coverage.viewpoints", (v) => String(v.length)],
  ["views, LP lower bound", "coverage.lower_bound", FIXED(1)],
  ["cycle time", "cycle_time_s", SECONDS],
  ["cycle time", "motion.cycle_time_s", SECONDS],
  ["  of which motion", "motion.motion_time_s", SECONDS],
  ["  of which dwell", "motion.dwell_time_s", SECONDS],
];

function at(obj, path) {
  let cur = obj;
  for (const key of path.split(".")) {
    if (cur === null || typeof cur !== "object" || !(key in cur)) return undefined;
    cur = cur[key];
  }
  return cur;
}

function flatten(obj, prefix, out, depth) {
  for (const [key, value] of Object.entries(obj)) {
    const name = prefix ? `${prefix}.${key}` : key;
    if (Array.isArray(value)) {
      if (value.length && value.every((v) => typeof v !== "object")) {
        out.push([name, value.length <= 6 ? value.join(", ") : `${value.length} values`]);
      } else {
        out.push([name, `${value.length} items`]);
      }
    } else if (value !== null && typeof value === "object") {
      if (depth < 3) flatten(value, name, out, depth + 1);
    } else if (typeof value === "number") {
      out.push([name, Number.isInteger(value) ? String(value) : value.toPrecision(4)]);
    } else if (value !== null) {
      out.push([name, String(value)]);
    }
  }
  return out;
}

export function figureRows(result) {
  if (!result || typeof result !== "object") return { headline: [], all: [] };
  const headline = [];
  const seen = new Set();
  for (const [label, path, fmt] of HEADLINE) {
    const v = at(result, path);
    if (v === undefined || v === null || seen.has(label)) continue;
    seen.add(label);
    headline.push([label, fmt(v)]);
  }
  // Table 2 of a demo summary: one row per tube
  if (Array.isArray(result.table2)) {
    for (const t of result.table2) {
      if (typeof t.computed_mm !== "number" || typeof t.nominal_mm !== "number") continue;
      const err = t.computed_mm - t.nominal_mm;
      const sign = err >= 0 ? "+" : "−";
      headline.push([
        `wall, ${t.tube}`,
        `${t.computed_mm.toFixed(2)} mm (nominal ${t.nominal_mm.toFixed(2)}, ${sign}${Math.abs(err).toFixed(2)})`,
      ]);
    }
  }
  return { headline, all: flatten(result, "", [], 0) };
}

export function fillTable(table, rows) {
  table.replaceChildren();
  for (const [name, value] of rows) {
    const tr = document.createElement("tr");
    const th = document.createElement("th");
    th.textContent = name;
    const td = document.createElement("td");
    td.textContent = value;
    tr.append(th, td);
    table.append(tr);
  }
}
