"""What DSCarver says to people: the text of reports and tables, shared by the command line, the
task panels and the GUI commands (none of them formats a result of its own).

Each function takes the summary a stage already made (plain dicts and numbers: `summary()` of
the core results, the carve report) and returns text; nothing here computes geometry or imports
FreeCAD. Setups and patches are numbered from 1, as the command line's --patch and the document
objects' Patch property count them.
"""

from __future__ import annotations

import os

from .core.choices import letter_of


def plural(count: int, noun: str) -> str:
    """'1 setup', '2 setups', '3 patches'."""
    if count == 1:
        return f"{count} {noun}"
    return f"{count} {noun}" + ("es" if noun.endswith(("ch", "sh", "s", "x")) else "s")


def vector(v, digits: int = 3) -> str:
    return "(" + ", ".join(f"{x:.{digits}f}" for x in v) + ")"


# --- inspect

def inspection(facts: dict, report) -> str:
    """`dscarver inspect`'s report: the part's facts (core.geometry.inspection) and the
    validation report's issues."""
    lines = [f"{facts['name']}: {facts['vertices']} vertices, {facts['faces']} faces"]
    for note in facts.get("notes", []):
        lines.append(f"  note: {note}")
    if "size" in facts:
        s = facts["size"]
        lines.append(f"  size            {s[0]:.2f} x {s[1]:.2f} x {s[2]:.2f} mm")
        lines.append(f"  area            {facts['area']:.1f} mm^2")
    if facts.get("volume") is not None:
        lines.append(f"  volume          {facts['volume']:.1f} mm^3")
    if "components" in facts:
        lines.append(f"  components      {facts['components']}")
    if facts.get("boundary_loops") is not None:
        lines.append(f"  boundary loops  {facts['boundary_loops']}")
    if facts.get("genus") is not None:
        lines.append(f"  genus           {facts['genus']}")
    if "edge_length" in facts:
        e = facts["edge_length"]
        lines.append(f"  edge length     {e['min']:.3f} / {e['mean']:.3f} / {e['max']:.3f} mm (min/mean/max)")
    if "curvature" in facts:
        c = facts["curvature"]
        lines.append(f"  curvature       k1 max {c['k1_max']:.3f}, k2 min {c['k2_min']:.3f} 1/mm "
                     f"(1st-99th percentile {c['k2_p1']:.3f} .. {c['k1_p99']:.3f}); convex positive")
        radius = facts.get("tightest_concave_radius_p1")
        lines.append("  concave radius  " + (f"{radius:.2f} mm at the 1st percentile (a ball of larger "
                                             "radius cannot reach the tightest hollows)"
                                             if radius else "none: the surface is convex"))
        if "curvature_scale_mm" in facts:
            radius = facts["tightest_concave_radius_p1_at_scale"]
            lines.append("                  " + (f"{radius:.2f} mm" if radius else "none") + " at the cutter's scale "
                         f"(the curvature over {facts['curvature_scale_mm']:.2f} mm, as finishing takes it)")
    if facts.get("self_intersecting_pairs") is not None:
        lines.append(f"  self-intersect  {facts['self_intersecting_pairs']} face pairs")
    if report.ok and not report.warnings:
        lines.append("validation: OK")
    else:
        lines.append(f"validation: {len(report.errors)} error(s), {len(report.warnings)} warning(s)")
        lines += ["  " + issue.format() for issue in report.issues]
    return "\n".join(lines)


# --- accessibility and setups

REUSED = "kept from an earlier run for this part and these settings (the results cache, DSCARVER_CACHE)"


def timings(values: dict, total: bool = False) -> str:
    text = ", ".join(f"{k} {v:.2f} s" for k, v in values.items())
    return text + (f"; total {sum(values.values()):.2f} s" if total else "")


def accessibility(summary: dict) -> str:
    """The accessibility analysis (core.access.accessibility.Accessibility.summary() plus
    'cutter_text')."""
    lines = [f"{summary['model']}: accessibility for a {summary['cutter_text']}",
             f"  cells           {summary['cells']} ({summary['counts']['probes']} probe points)",
             f"  tool directions {summary['directions']} ({summary['direction_spacing_deg']:.1f} deg apart)",
             f"  orientations    {summary['orientations']} ({summary['settings']['sampling']}), "
             f"tilt limit {summary['settings']['tilt_limit']:g} deg, cone {summary['settings']['cone_angle']:g} deg",
             f"  area            {summary['area']:.1f} mm^2, reached {summary['accessible_area']:.1f}, "
             f"unreachable {summary['inaccessible_area']:.1f} ({summary['inaccessible_cells']} cells)",
             f"  best single orientation reaches {summary['best_orientation_cells']} cells, up = "
             + vector(summary["best_orientation"])]
    if summary["ball_residual_area"] > 0:
        lines.append(f"  ball leaves material (dents narrower than it) on {summary['ball_residual_area']:.1f} "
                     f"mm^2 of reached cells")
    for region in summary["inaccessible_regions"][:10]:
        lines.append(f"  unreachable     {region['area']:7.1f} mm^2 at {vector(region['centre'], 1)}: "
                     f"{region['reason']} ({region['cells']} cells)")
    if len(summary["inaccessible_regions"]) > 10:
        lines.append(f"  ... and {len(summary['inaccessible_regions']) - 10} smaller unreachable regions")
    lines.append("  time            " + timings(summary["timings"], total=True)
                 + f"; {summary['counts']['rays']:,} rays")
    return "\n".join(lines + _reused(summary))


def _reused(summary: dict) -> list:
    """The analyses read from the cache: their times are those of the run that computed them."""
    reused = summary.get("reused") or []
    return [f"  reused          {' and '.join(reused)}: {REUSED}; its times are its first run's"] if reused else []


def setups(summary: dict) -> str:
    """The setup decomposition (core.setups.decomposition.Decomposition.summary()); setups and
    patches numbered from 1."""
    exact = summary["exact_setups"]
    lines = [f"{summary['model']}: {plural(summary['setups'], 'setup')}, {plural(summary['patches'], 'patch')} "
             f"(greedy cover {plural(summary['greedy_setups'], 'setup')}"
             + (f", exact {exact}{' proven minimal' if summary['proven_minimum'] else ''}" if exact else "") + ")"]
    for k, setup in enumerate(summary["setup_list"]):
        lines.append(f"  setup {k + 1}: part's {vector(setup['up'])} up; patches "
                     + ", ".join(str(p + 1) for p in setup["patches"]))
    lines.append("  patch  setup   cells   area mm^2   A deg    C deg   axis (part frame)")
    for k, p in enumerate(summary["patch_list"]):
        lines.append(f"  {k + 1:5d}  {p['setup'] + 1:5d}  {p['cells']:6d}  {p['area']:10.1f}  {p['a_deg']:6.1f}  "
                     f"{p['c_deg']:7.1f}   {vector(p['axis'])}")
    lines.append(f"  unreachable {summary['inaccessible_area']:.1f} mm^2; unfinished specks "
                 f"{summary['unassigned_area']:.1f} mm^2")
    tried = "; ".join(f"{t['patches']} patches" for t in summary["solutions_tried"])
    lines.append(f"  covers tried: {tried}")
    lines.append("  time            " + timings(summary["timings"]))
    return "\n".join(lines + _reused(summary))


# --- carve and measure

def carve(report: dict, out_dir: str, written: list) -> str:
    """What `dscarver carve` and `dscarver finish` made (the carve report) and the files written."""
    lines = [f"{report['model']}: {plural(report['setups'], 'program')}, {plural(report['patches'], 'patch')}, "
             f"{plural(report['cutting_runs'], 'cutting run')}, {report['path_length_mm']:.0f} mm of path"]
    for patch in report["patch_list"]:
        lines.append(f"  {patch['job']:8s} {patch['name']:28s} {patch['area_mm2']:8.1f} mm^2  "
                     f"{patch['path_length_mm']:8.1f} mm  runs {patch['cutting_runs']}  "
                     f"lifted {patch['lifted_area_mm2']:.1f} mm^2  unmachinable {patch['unmachinable_area_mm2']:.1f} mm^2"
                     + (f"  in {patch['pieces']} pieces (memory)" if patch.get("pieces", 1) > 1 else ""))
    if len(report.get("tools", [])) > 1:
        lines += tools(report["tools"])
    if report.get("roughing"):
        lines += roughing(report["roughing"])
    on = f" (operations on {report['workers']} processes)" if report.get("workers", 1) > 1 else ""
    lines.append("  time    " + ", ".join(f"{k[:-2]} {v:.1f} s" for k, v in report["timings_s"].items()) + on)
    if report.get("reused"):
        lines.append(f"  reused  {' and '.join(report['reused'])}: {REUSED}")
    lines += [f"  wrote {os.path.join(out_dir, name)}" for name in written]
    return "\n".join(lines)


def tools(rows: list) -> list:
    """Per tool of a carve: what it roughs or finishes, its path and its machining time."""
    def what(row):
        if row["kind"] == "rough":
            return f"{row['diameter']:g} mm end mill (rough): {plural(row['operations'], 'operation')}, " \
                   f"{row['removed_mm3'] / 1000:.1f} cm^3 removed"
        return f"{row['diameter']:g} mm ball end ({row['kind']}): {plural(row['operations'], 'operation')}, " \
               f"{row['area_mm2']:.1f} mm^2"
    return [f"  T{row['tool']:<3d} {what(row)}, {row['path_length_mm'] / 1000:.2f} m, {row['time_s'] / 60:.1f} min"
            for row in rows]


def roughing(entries: list) -> list:
    """Per setup its roughing: levels, material removed and left, air cut, and what holds the part."""
    lines = []
    for r in entries:
        lines.append(f"  {r['operation']}: {plural(r['levels'], 'level')}, {r['removed_mm3'] / 1000:.1f} cm^3 removed, "
                     f"{r['stock_after_mm3'] / 1000:.1f} cm^3 of stock left, {100 * r['air_share']:.1f}% of the feed "
                     f"in air, {r['time_s'] / 60:.1f} min")
        hold = r["holding"]
        if hold["face"] != "none":
            lines.append(f"    holding: the stock's bottom {hold['height_mm']:g} mm "
                         f"({'kept' if hold['kept'] else 'may be cut away'}); {hold['note']}")
    return lines


def rest(summary: dict, area: float) -> list:
    """What the rest tools leave: the area above 1.1 x target before and after them, and the
    regions no tool reaches."""
    def share(value):
        return f"{value:.1f} mm^2 ({100 * value / area:.1f}%)" if area > 0 else f"{value:.1f} mm^2"

    lines = [f"  rest finishing: above 1.1 x target after the finishing {share(summary['left_before_mm2'])}, "
             f"after the rest tools {share(summary['left_after_mm2'])}"]
    for region in summary["unreached_regions"][:5]:
        lines.append(f"    no tool {region['area_mm2']:7.1f} mm^2 at {vector(region['centre'], 1)}: {region['reason']}")
    spots = summary["spots_left"]
    if spots["count"]:
        lines.append(f"    and {plural(spots['count'], 'spot')} the rest passes leave above 1.1 x target, "
                     f"{spots['area_mm2']:.1f} mm^2 of faces")
    return lines


def carve_in_document(part_label: str, setup_count: int, ops: list, jobs: list) -> str:
    """The GUI's Carve command: what it added to the document (ops: (runs, path mm) per op)."""
    return (f"DSCarver carve: {part_label}: {plural(setup_count, 'setup')}, {plural(len(ops), 'patch')}, "
            f"{plural(sum(runs for runs, _ in ops), 'cutting run')}, "
            f"{sum(length for _, length in ops) / 1000.0:.2f} m of path in " + ", ".join(jobs))


def measurement(model: str, summary: dict) -> str:
    """`dscarver measure`: per program and over the whole part (core.verify.measurement.CarveCheck)."""
    lines = [f"{model}: {plural(len(summary['programs']), 'program')}, target {summary['target_mm']:g} mm",
             f"  {'program':28s} {'runs':>5s} {'sharp':>6s} {'path m':>7s} {'time s':>7s} {'gouge mm':>9s}"]
    for row in summary["programs"]:
        lines.append(f"  {row['program']:28s} {row['segments']:5d} {100 * row['sharp_turns']:5.1f}% "
                     f"{row['path_length_mm'] / 1000:7.2f} {row['time_s']:7.0f} {row['gouge_mm']:9.4f}")
    if summary.get("tools_measured"):
        lines.append(f"  only the cuts of tool{'s' if len(summary['tools_measured']) > 1 else ''} "
                     + ", ".join(f"T{n}" for n in summary["tools_measured"]))
    if "reachable_share" in summary:
        lines.append(f"  the area the tools reach ({100 * summary['reachable_share']:.1f}% of the part): "
                     f"{100 * summary['within_1.1_target_reachable']:.1f}% within 1.1 x target")
    lines.append(f"  whole part: {100 * summary['within_1.1_target']:.1f}% within 1.1 x target, "
                 f"{100 * summary['cut_share']:.1f}% reached; scallop max {summary['scallop_max_mm']:.3f}, "
                 f"mean {summary['scallop_mean_mm']:.4f}, p99 {summary['scallop_p99_mm']:.4f} mm; "
                 f"gouge {summary['gouge_mm']:.4f} mm; {summary['time_s'] / 60:.1f} min in all")
    return "\n".join(lines)


def verification(model: str, summary: dict) -> str:
    """`dscarver verify`: the stock, each program's findings, the part's remaining material and
    gouges, and the verdict (core.verify.simulation.Verification.summary)."""
    res, rem, gouge = summary["resolution"], summary["remaining"], summary["gouge"]
    lines = [f"{model}: {plural(len(summary['programs']), 'program')} on {summary['stock']['describe']} "
             f"({summary['stock']['volume_mm3'] / 1000:.1f} cm^3); dexels {res['dexel_spacing_mm']:.3f} mm, "
             f"{res['blades']} blades {res['blade_spacing_mm']:.3f} mm apart, {res['memory_mb']:.0f} MB",
             f"  {'program':22s} {'time min':>8s} {'removed cm3':>11s} {'rapids in':>9s} {'shank in':>8s} "
             f"{'holder in':>9s} {'full width':>10s} {'axial mm':>8s}"]
    for row in summary["programs"]:
        lines.append(f"  {row['program']:22s} {row['time_s'] / 60:8.1f} {row['removed_mm3'] / 1000:11.2f} "
                     f"{row['rapids_through_material']['moves']:9d} {row['shank_in_material']['moves']:8d} "
                     f"{row['holder_in_material']['moves']:9d} {row['full_width_moves']:10d} "
                     f"{row['max_axial_depth_mm']:8.2f}")
    tools = ", ".join(f"T{k} {v / 60:.1f} min" for k, v in summary["time_by_tool_s"].items())
    lines.append(f"  machining {summary['time_s'] / 60:.1f} min ({tools})")
    lines.append(f"  remaining on the part: {100 * rem['within_target']:.1f}% within the target "
                 f"({summary['target_mm']:g} mm), {100 * rem['within_1.1_target']:.1f}% within 1.1 x, "
                 f"{100 * rem['above_0.1_mm']:.1f}% above 0.1 mm; max {rem['max_mm']:.3f} mm, "
                 f"p99 {rem['p99_mm']:.3f} mm; {rem['excess_volume_mm3'] / 1000:.2f} cm^3 of stock left above the part")
    if "reachable_share" in rem:
        lines.append(f"  of the area the tools reach ({100 * rem['reachable_share']:.1f}% of the part): "
                     f"{100 * rem['within_1.1_target_reachable']:.1f}% within 1.1 x target")
    if rem["part_outside_stock"] > 0:
        lines.append(f"  {100 * rem['part_outside_stock']:.1f}% of the part lies outside the stock")
    lines.append(f"  gouge: max {gouge['max_mm']:.4f} mm (tolerance {gouge['tolerance_mm']:g} mm)"
                 + "".join(f"\n    {p['depth_mm']:.3f} mm at ({p['at'][0]:.2f}, {p['at'][1]:.2f}, {p['at'][2]:.2f}), "
                           f"{p['area_mm2']:.2f} mm^2, {p['program']} line {p['line']}" for p in gouge["places"]))
    if summary["ok"]:
        lines.append("  verified: no gouge, no shank or holder in material, no rapid through material")
    else:
        lines.append("  NOT verified:" + "".join(f"\n    {f}" for f in summary["failures"]))
    return "\n".join(lines)


# --- comparison of patterns (the paper's Table 2)

# (key in a Measurement row, short title, long title, format of the value)
COMPARE_COLUMNS = [("segments", "segments", "segments", "{:d}"),
                   ("sharp_turns", "sharp %", "sharp turns", "{:.1%}"),
                   ("path_length_m", "path m", "path m", "{:.2f}"),
                   ("time_s", "time s", "time s", "{:.0f}"),
                   ("scallop_max_mm", "max mm", "scallop max mm", "{:.3f}"),
                   ("scallop_mean_mm", "mean mm", "scallop mean mm", "{:.4f}"),
                   ("within_1.1_target", "<=1.1h", "within 1.1 x target", "{:.1%}"),
                   ("gouge_mm", "gouge", "gouge mm", "{:.4f}")]


def compare_cells(row: dict) -> list[str]:
    """A pattern's measured row as the formatted values of COMPARE_COLUMNS."""
    row = row | {"path_length_m": row["path_length_mm"] / 1000.0}
    return [fmt.format(row[key]) for key, _, _, fmt in COMPARE_COLUMNS]


def comparison(tables: list[dict], machine) -> str:
    """`dscarver compare`: the Table 2 line of every patch, then each pattern's measurements."""
    lines = []
    patterns = list(tables[0]["patterns"])
    letters = [letter_of(p) for p in patterns]
    head = (f"{'patch':>26s} " + " ".join(f"#sg{x:1s}" for x in letters) + " "
            + " ".join(f"%tn{x:1s}" for x in letters) + " "
            + " ".join(f"{'t_' + x:>6s}" for x in letters))
    lines.append(head)
    for t in tables:
        rows = t["patterns"]
        lines.append(f"{t['patch'][-26:]:>26s} " + " ".join(f"{rows[p]['segments']:4d}" for p in patterns) + " "
                     + " ".join(f"{100 * rows[p]['sharp_turns']:3.1f}%" for p in patterns) + " "
                     + " ".join(f"{rows[p]['time_s']:6.0f}" for p in patterns))
    lines.append("")
    for t in tables:
        lines.append(f"{t['patch']}: {t['area_mm2']:.0f} mm^2, tool axis {vector(t['axis'])}, "
                     f"target {t['target_mm']:g} mm")
        lines.append(f"  {'pattern':8s} " + " ".join(f"{short:>8s}" for _, short, _, _ in COMPARE_COLUMNS))
        for p, row in t["patterns"].items():
            lines.append(f"  {p:8s} " + " ".join(f"{cell:>8s}" for cell in compare_cells(row)))
    lines.append(f"time: planner with {machine.acceleration:g} mm/s^2 per axis, junction deviation "
                 f"{machine.junction_deviation:g} mm, feed {machine.feed:g} mm/min, rapids {machine.rapid:g} mm/min; "
                 "sharp: share of 50,000 path points whose 0.2 mm circle the path splits below 30%")
    return "\n".join(lines)


def unfinished_share(carved: dict) -> float:
    """Share of the part's area that got no path: what no orientation reaches and the specks no
    patch took (not the round holes left to drilling nor the strips along sharp inside edges,
    which are a drill's and an end mill's: no ball end finishes them)."""
    area = carved.get("area_mm2") or 0.0
    missing = carved.get("inaccessible_area_mm2", 0.0) - carved.get("drilled_area_mm2", 0.0) \
        - carved.get("end_mill_area_mm2", 0.0) + carved.get("unassigned_area_mm2", 0.0)
    return missing / area if area > 0 else 0.0


def unfinished(carved: dict, threshold_percent: float) -> str:
    """What the programs do not finish: the area with no path (unreached, specks), and the area
    passed over but left above the target (the ball does not fit; lifted out of folds)."""
    area = carved.get("area_mm2") or 0.0

    def share(value):
        return f"{value:.1f} mm^2 ({100 * value / area:.1f}%)" if area > 0 else f"{value:.1f} mm^2"

    drilled, edges = carved.get("drilled_area_mm2", 0.0), carved.get("end_mill_area_mm2", 0.0)
    unreached = max(0.0, carved['inaccessible_area_mm2'] - drilled - edges)     # no -0.0 from rounding
    lines = [f"  no path: {share(unreached + carved.get('unassigned_area_mm2', 0.0))} "
             f"of {area:.1f} mm^2 (unreached {unreached:.1f}, "
             f"unfinished specks {carved.get('unassigned_area_mm2', 0.0):.1f}; limit {threshold_percent:g}%)"]
    if drilled > 0:
        lines.append(f"  left to drilling or boring: {share(drilled)} (round holes narrower than twice the ball: "
                     "inspect names them)")
    if edges > 0:
        lines.append(f"  left to an end mill: {share(edges)} (along sharp inside edges, into which no ball end "
                     "reaches)")
    for region in carved.get("inaccessible_regions", [])[:5]:
        lines.append(f"    unreached {region['area']:7.1f} mm^2 at {vector(region['centre'], 1)}: {region['reason']}")
    lines.append(f"  above the target: unmachinable {share(carved['unmachinable_area_mm2'])} (the ball does not "
                 f"fit), lifted {share(carved['lifted_area_mm2'])} (material left in folds)")
    if "rest" in carved:
        lines += rest(carved["rest"], area)
    return "\n".join(lines)
