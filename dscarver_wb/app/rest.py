"""Rest finishing in the document: after the finishing operations of every setup's Job, for each
smaller ball of the tool list, largest first, the faces still above the target that it reaches
along one of the setups' patch axes (core.finish.rest) become `DSCarver Rest Finish` operations
at the end of that patch's Job, each rest tool with a tool controller of its own per Job (tool
numbers 2, 3, ... after the finishing ball's 1). The paths of each tool's operations count for
the next tool's plan; what no tool reaches is kept by region with its reason.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..core.errors import DSCarverError
from ..core.finish.rest import RestSettings, rest_rounds
from . import cam, parallel, rest_finish
from .feature import kind

FIRST_REST_NUMBER = 2


@dataclass
class RestOutcome:
    """What the rest finishing did: per tool its operations, the area above the target before
    the first rest tool and after the last, and the regions no tool reaches."""
    tools: list = field(default_factory=list)        # [{"number", "cutter", "ops", "left_mm2", "reached_mm2"}]
    left_before_mm2: float = 0.0
    left_after_mm2: float = 0.0
    unreached: list = field(default_factory=list)     # core.finish.rest.unreached_regions: face counts,
                                                      # and the triangles of those no tool reaches
    failed: list = field(default_factory=list)        # rest operations that could not be made, and why
    timings: dict = field(default_factory=dict)

    @property
    def ops(self) -> list:
        return [op for t in self.tools for op in t["ops"]]


def add_rest_operations(document, setups_obj, jobs: list, cutters: list, controllers, recompute,
                        listener=None, settings: RestSettings = RestSettings(), **op_values) -> RestOutcome:
    """Plan and add the rest operations for the recomputed finishing operations of `jobs`
    [(JobPlan, job, [ops])] (each gets its rest ops appended to its list); `controllers`: the
    RestControllers these Jobs were made with; `recompute(document, objects, listener)` as
    app.carve's; `op_values`: ScallopHeight, Pattern, Kinematics, Machine."""
    started = time.perf_counter()
    op_values = dict(op_values, RefineIterations=min(int(op_values.get("RefineIterations", settings.refine_iterations)),
                                                     settings.refine_iterations))
    outcome = RestOutcome()
    decomposition = setups_obj.Proxy.result(setups_obj)
    acc = decomposition.accessibility
    finished = {op.Patch - 1: op for _, _, ops in jobs for op in ops if kind(op) == "FermatFinish"}
    owner = {k: entry for entry in jobs for k in entry[0].patches}
    # One sweep per ball: a residual evaluation per operation would repeat the same queries.
    swept = [([run for op in finished.values() if getattr(op.Proxy, "path", None) is not None
               for run in op.Proxy.path.runs("centres")], acc.cutter.ball_radius)]

    def realise(n, round_):
        number = FIRST_REST_NUMBER + n
        ops = []
        for patch in round_.patches:
            plan, job, job_ops = owner[patch.key]
            source = finished[patch.key]
            op = rest_finish.create(job, controllers.of(job, number), setups_obj, patch.key + 1,
                                    patch.faces, name=f"{plan.name}Rest{number}Patch{patch.key + 1}",
                                    FlipA=source.FlipA, CTurns=source.CTurns,
                                    HoldingSlab=source.HoldingSlab, **op_values)
            job_ops.append(op)
            ops.append(op)
        if ops:
            parallel.prefetch_operations(ops)
            try:
                recompute(document, ops, listener)
            except DSCarverError:
                failed = [op for op in ops if "Invalid" in op.State]
                if not failed:
                    raise
                for op in failed:       # reported, and the rest of the carve goes on
                    outcome.failed.append({"operation": op.Label, "tool": number, "problem": op.getStatusString()})
                    owner[int(op.Patch) - 1][2].remove(op)
                    ops.remove(op)
                    document.removeObject(op.Name)
                document.recompute()
        outcome.tools.append({"number": number, "cutter": round_.cutter, "ops": ops, "left_mm2": round_.left_area,
                              "reached_mm2": round_.reached_area})
        return [op.Proxy.path for op in ops]

    drilled = None if acc.drilled is None else acc.drilled[acc.cells.face_cell]     # left to drilling
    result = rest_rounds(acc.cells.mesh, acc.mesh, swept, float(op_values["ScallopHeight"]), cutters,
                         [(k, decomposition.patches[k].axis) for k in sorted(finished)], realise, settings, listener,
                         skip=drilled, mapper=parallel.map_calls)
    outcome.left_before_mm2, outcome.left_after_mm2 = result.left_before_mm2, result.left_after_mm2
    mesh = acc.cells.mesh
    outcome.unreached = [{k: v for k, v in r.items() if k != "faces"} | {"faces": int(len(r["faces"]))}
                         | ({"triangles": np.round(mesh.vertices[mesh.faces[r["faces"]]], 5).reshape(-1, 9).tolist()}
                            if r["unreachable"] else {})
                         for r in result.unreached]
    outcome.timings["rest_s"] = time.perf_counter() - started
    return outcome


class RestControllers:
    """Per Job and rest tool a ball-end tool controller, tool numbers 2, 3, ... (app.cam.carve_jobs
    calls it for each Job as it is made, before any operation: adding one later recomputes them)."""

    def __init__(self, document, cutters: list, options):
        self.document, self.cutters, self.options = document, cutters, options
        self.made = {}

    def __call__(self, job) -> None:
        for n, cutter in enumerate(self.cutters):
            number = FIRST_REST_NUMBER + n
            existing = cam.ball_end_of(job, cutter.diameter)
            if existing is not None and int(existing.ToolNumber) == number:     # a Job made before
                self.made[(job.Name, number)] = existing
                continue
            controller = cam.ball_end_controller(self.document, cutter.diameter, cutter.flute_length,
                                                 cutter.shank_diameter, feed=self.options.feed,
                                                 spindle=self.options.spindle, number=number,
                                                 name=f"TC {cutter.diameter:g} mm ball end, rest, {job.Label}")
            job.Proxy.addToolController(controller)
            self.made[(job.Name, number)] = controller

    def of(self, job, number: int):
        return self.made[(job.Name, number)]
