"""One render node frame of Lucy: where a frame's time goes, and what was cut.

In the real ``bpy``, Lucy is built and framed as ``lucy render`` does (``render_setup``),
then ``program_render.setup_program_render`` configures the program picture. Each frame
the pose changes (so no picture is a cached one), then :class:`ProgramRenderer` times its
stages: ``depsgraph`` (the view layer's evaluation of the new pose), ``render``
(``bpy.ops.render.render``) and ``write`` (the pixels read back and the PNG written
atomically). Figures are medians over the frames after a first, unscored one (EEVEE's
first render compiles its shaders); frames per second is the timed frames over their wall
time, pose change included.

Then the findings, side by side in one process: each candidate setting is one
configuration, and the configurations take turns, one render each per round, so that a
busy machine slows them alike (median over the rounds).

    .venv/bin/python bench/render_node_frame.py [--renders 8] [--eevee-renders 1] [--rounds 5]
        [--eevee-findings ROUNDS]

Results go to ``docs/bench-render-frame.md``. Under 3 minutes on the shared 2-core build
machine.
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RESOLUTIONS = ((480, 270), (960, 540), (1920, 1080))


def _ms(seconds: float) -> str:
    return f"{seconds * 1000:.1f}"


class Poser:
    """A new pose per call: Lucy's root turns and her first bones bend, by the call count."""

    def __init__(self, armature) -> None:
        self.bones = list(armature.pose.bones)[:8]
        for bone in self.bones:
            bone.rotation_mode = "QUATERNION"
        self.count = 0

    def __call__(self) -> None:
        self.count += 1
        for k, bone in enumerate(self.bones):
            half = 0.15 * math.sin(0.7 * self.count + k)
            axis = (0.0, 0.0, 1.0) if k == 0 else (1.0, 0.0, 0.0)
            bone.rotation_quaternion = (math.cos(half), *(math.sin(half) * a for a in axis))


def engine_run(
    bpy, program, poser, work: Path, engine: str, size, renders: int, warm: bool
) -> dict:
    """Median stage seconds and frames per second of ``renders`` frames (after an
    unscored one when ``warm``: the engine's first in this process)."""
    options = program.ProgramOptions(engine=engine, resolution=size)
    scene = bpy.context.scene
    program.setup_program_render(scene, options)
    renderer = program.ProgramRenderer(scene.name, options)
    stages = {"depsgraph": [], "render": [], "write": []}
    first = None
    start = time.perf_counter()
    for k in range(renders + int(warm)):
        poser()
        timed = renderer.render()
        timed["write"] = renderer.write(work / f"{engine}-{size[0]}.png")
        if warm and k == 0:
            first = sum(timed.values())
            start = time.perf_counter()
            continue
        for name, seconds in timed.items():
            stages[name].append(seconds)
    elapsed = time.perf_counter() - start
    return {
        "engine": engine,
        "resolution": f"{size[0]}x{size[1]}",
        "renders": renders,
        "first_s": first,
        **{name: statistics.median(values) for name, values in stages.items()},
        "fps": renders / elapsed,
    }


def _render_configs(bpy, scene) -> dict:
    """The render-stage candidates, each a function setting the scene for it."""
    render, display = scene.render, scene.display

    def config(aa="OFF", size=(480, 270), post=False, light="STUDIO", **flags):
        def apply():
            display.render_aa = aa
            render.resolution_x, render.resolution_y = size
            render.use_compositing = render.use_sequencer = post
            display.shading.light = light
            render.use_lock_interface = flags.get("lock", False)
            render.use_persistent_data = flags.get("persistent", False)
            render.threads_mode = "FIXED" if flags.get("threads") else "AUTO"
            render.threads = flags.get("threads") or 1

        return apply

    return {
        "before: AA 8 samples, compositor and sequencer on": config("8", post=True),
        "AA 8 samples": config("8"),
        "AA 5 samples": config("5"),
        "AA FXAA (one sample, a filter)": config("FXAA"),
        "AA off (one sample): adopted": config(),
        "AA off, compositor and sequencer on": config(post=True),
        "AA off, lock interface": config(lock=True),
        "AA off, persistent data": config(persistent=True),
        "AA off, 1 render thread": config(threads=1),
        FLAT: config(light="FLAT"),
        "AA off at 48x27 (the fixed cost)": config(size=(48, 27)),
        "AA 8 samples at 48x27": config("8", size=(48, 27)),
    }


EMPTY = "a scene with only a camera (the pipeline alone)"


def _empty_stage(bpy, program):
    """A second scene, set up alike, holding nothing but a camera."""
    empty = bpy.data.scenes.new("Empty stage")
    camera = bpy.data.objects.new("Empty stage camera", bpy.data.cameras.new("Empty stage"))
    empty.collection.objects.link(camera)
    empty.camera = camera
    program.setup_program_render(empty, program.ProgramOptions())
    return empty


def _sized(scene, size):
    def apply():
        scene.render.resolution_x, scene.render.resolution_y = size
        return scene

    return apply


def render_findings(bpy, program, poser, rounds: int) -> list[tuple[str, float, float]]:
    """(candidate, median render seconds, median depsgraph seconds) at 480x270, taking
    turns."""
    scene = bpy.context.scene
    program.setup_program_render(scene, program.ProgramOptions())
    configs = _render_configs(bpy, scene)
    empty = _empty_stage(bpy, program)
    for size in ((48, 27), (480, 270)):
        configs[f"{EMPTY} at {size[0]}x{size[1]}"] = _sized(empty, size)
    times = {name: ([], []) for name in configs}
    for _ in range(rounds + 1):  # the first round unscored
        for name, apply in configs.items():
            target = apply() or scene
            poser()
            start = time.perf_counter()
            bpy.context.view_layer.update()
            evaluated = time.perf_counter()
            bpy.ops.render.render(write_still=False, scene=target.name)
            times[name][0].append(time.perf_counter() - evaluated)
            times[name][1].append(evaluated - start)
    configs["AA off (one sample): adopted"]()
    return [
        (name, statistics.median(r[1:]), statistics.median(d[1:])) for name, (r, d) in times.items()
    ]


def _write_configs(bpy, program, scene, renderer, work: Path) -> dict:
    """The write-stage candidates at one render, each a function writing one frame."""
    result = next(i for i in bpy.data.images if i.type == "RENDER_RESULT")
    image = scene.render.image_settings

    def blender_png(compression: int, stamp: bool = False):
        def write():
            image.compression = compression
            scene.render.use_stamp_date = scene.render.use_stamp_time = stamp
            scene.render.use_stamp_render_time = scene.render.use_stamp_frame = stamp
            path = work / f"blender-{compression}-{stamp}.png"
            result.save_render(str(path), scene=scene)
            return path

        return write

    def own_png(level: int):
        def write():
            path = work / f"own-{level}.png"
            # The read-back counted, as a new render's would be.
            pixels = renderer.pixels(read_again=True)
            program.write_atomically(path, program.encode_png(pixels, level))
            return path

        return write

    def readback():
        renderer.pixels(read_again=True)

    return {
        "Blender save_render PNG, compression 15 (before)": blender_png(15),
        "Blender save_render PNG, compression 15, date/time/frame metadata": blender_png(15, True),
        "Blender save_render PNG, compression 0": blender_png(0),
        "Blender save_render PNG, compression 50": blender_png(50),
        "pixels() alone (Targa read-back)": readback,
        "pixels() + PNG here, zlib 1, atomic: adopted": own_png(1),
        "pixels() + PNG here, zlib 3, atomic": own_png(3),
        "pixels() + PNG here, zlib 6, atomic": own_png(6),
    }


def write_findings(bpy, program, work: Path, rounds: int) -> list[tuple[str, float, int]]:
    """(candidate, median seconds, bytes) of writing one 480x270 frame, taking turns;
    plus ``write_still`` (a render with ``write_still=True`` against one without)."""
    scene = bpy.context.scene
    options = program.ProgramOptions(samples=5)  # anti-aliased edges: a realistic PNG
    program.setup_program_render(scene, options)
    renderer = program.ProgramRenderer(scene.name, options)
    renderer.render()
    configs = _write_configs(bpy, program, scene, renderer, work)
    times = {name: [] for name in configs}
    sizes = {}
    for _ in range(rounds + 1):
        for name, write in configs.items():
            start = time.perf_counter()
            path = write()
            times[name].append(time.perf_counter() - start)
            sizes[name] = path.stat().st_size if path else 0
    program.setup_program_render(scene, program.ProgramOptions())
    scene.render.filepath = str(work / "still.png")
    scene.render.use_file_extension = False
    still = {True: [], False: []}
    for _ in range(rounds + 1):
        for flag in (False, True):
            start = time.perf_counter()
            bpy.ops.render.render(write_still=flag)
            still[flag].append(time.perf_counter() - start)
    findings = [(name, statistics.median(v[1:]), sizes[name]) for name, v in times.items()]
    extra = statistics.median(still[True][1:]) - statistics.median(still[False][1:])
    findings.append(("write_still=True, less the same render without it", extra, 0))
    return findings


def eevee_findings(bpy, program, poser, rounds: int) -> list[tuple[str, float]]:
    """(candidate, median render seconds) of EEVEE at 160x90, 1 sample, taking turns."""
    scene = bpy.context.scene
    program.setup_program_render(scene, program.ProgramOptions("eevee", (160, 90)))
    eevee = scene.eevee

    def config(shadows=True, fast_gi=True):
        def apply():
            eevee.use_shadows = shadows
            eevee.use_fast_gi = fast_gi

        return apply

    configs = {
        "EEVEE as set up (shadows, fast GI)": config(),
        "EEVEE without shadows": config(shadows=False),
        "EEVEE without fast GI": config(fast_gi=False),
        "EEVEE without either": config(False, False),
    }
    times = {name: [] for name in configs}
    config()()
    poser()
    bpy.ops.render.render(write_still=False)  # the shaders compiled before the turns
    for _ in range(rounds):
        for name, apply in configs.items():
            apply()
            poser()
            start = time.perf_counter()
            bpy.ops.render.render(write_still=False)
            times[name].append(time.perf_counter() - start)
    config()()
    return [(name, statistics.median(v)) for name, v in times.items()]


def machine_lines(bpy) -> list[str]:
    import gpu

    cpu = "unknown CPU"
    with open("/proc/cpuinfo", encoding="utf-8") as info:
        for line in info:
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    return [
        f"Machine: {cpu}, {os.cpu_count()} cores (shared with other builds: load average "
        f"{os.getloadavg()[0]:.1f} after the first part), {platform.machine()}, Python "
        f"{platform.python_version()}, bpy {bpy.app.version_string}, headless; OpenGL "
        f"through {gpu.platform.renderer_get()}.",
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--renders", type=int, default=8, help="Workbench frames per size")
    parser.add_argument("--eevee-renders", type=int, default=1, help="EEVEE frames per size")
    parser.add_argument("--rounds", type=int, default=5, help="rounds of the side by side")
    parser.add_argument(
        "--eevee-findings",
        type=int,
        default=0,
        metavar="ROUNDS",
        help="also time EEVEE's shadows and fast GI side by side (ROUNDS turns; slow)",
    )
    parser.add_argument("--json", help="also write the figures as JSON here")
    parser.add_argument("--out", default=str(REPO / "docs" / "bench-render-frame.md"))
    args = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="lucy-bench-render-"))
    os.environ.setdefault("BLENDER_USER_RESOURCES", str(work / "blender-user"))
    began = time.monotonic()
    import bpy

    from lucy_live.addon.blender.extension_loader import load_checkout_as_extension

    ext = load_checkout_as_extension(REPO)

    def module(name):
        return importlib.import_module(f"{ext.__name__}.{name}")

    program = module("addon.blender.program_render")
    render_setup = module("addon.blender.render_setup")
    bpy.ops.wm.read_homefile(use_empty=True)
    scene = bpy.context.scene
    poser = Poser(module("rigs.build_lucy").build_lucy_rig(scene))
    render_setup.setup_render(scene, render_setup.RenderOptions(transparent=True))
    renders = render_findings(bpy, program, poser, args.rounds)
    machine = machine_lines(bpy)  # after a render: the GPU module answers once it has drawn
    writes = write_findings(bpy, program, work, args.rounds)
    runs = [
        engine_run(bpy, program, poser, work, engine, size, count, warm=size == RESOLUTIONS[0])
        for engine, count in (("workbench", args.renders), ("eevee", args.eevee_renders))
        for size in RESOLUTIONS
    ]
    eevee = eevee_findings(bpy, program, poser, args.eevee_findings) if args.eevee_findings else []
    text = report(machine, runs, renders, writes, eevee, args, time.monotonic() - began)
    if args.json:
        Path(args.json).write_text(
            json.dumps({"runs": runs, "render_findings": renders, "write_findings": writes})
        )
    Path(args.out).write_text(text)
    print(text)
    shutil.rmtree(work, ignore_errors=True)  # the frames written and Blender's user folder
    return 0


def report(machine, runs, renders, writes, eevee, args, seconds: float) -> str:
    lines = [
        "# One render node frame of Lucy: stage costs, and the fixed cost cut",
        "",
        "Generated by `bench/render_node_frame.py` (do not edit by hand). Lucy built and "
        "framed as `lucy render` does, the program picture configured by "
        "`program_render.setup_program_render` (transparent film, straight alpha, the "
        "options' defaults: Workbench samples 1, i.e. its AA off; EEVEE 1 sample), the pose "
        "changed before every frame.",
        "",
        *machine,
        "",
        "## Frames",
        "",
        f"Median seconds per stage over {args.renders} Workbench and {args.eevee_renders} "
        "EEVEE frames at each size (each engine's first frame in the process unscored, "
        "shown apart: EEVEE's compiles its shaders); frames per second: the timed frames "
        "over their wall time. Goal: Workbench at 480x270 at least 12.5 fps (80 ms a "
        "frame, the PNG written).",
        "",
        "| engine | resolution | depsgraph (ms) | render (ms) | write (ms) | frame (ms) "
        "| fps | first frame (ms) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        frame = r["depsgraph"] + r["render"] + r["write"]
        lines.append(
            f"| {r['engine']} | {r['resolution']} | {_ms(r['depsgraph'])} | {_ms(r['render'])} "
            f"| {_ms(r['write'])} | {_ms(frame)} | {r['fps']:.2f} "
            f"| {'' if r['first_s'] is None else _ms(r['first_s'])} |"
        )
    lines += [
        "",
        "## Where the render's time goes (Workbench, 480x270)",
        "",
        f"Each candidate one configuration; they take turns, one render each per round, "
        f"{args.rounds} rounds after an unscored one; median seconds of "
        "`bpy.ops.render.render` and of the view layer's evaluation of the new pose.",
        "",
        "| candidate | render (ms) | depsgraph (ms) |",
        "|---|---|---|",
        *(f"| {name} | {_ms(r)} | {_ms(d)} |" for name, r, d in renders),
        "",
        "## Where the write's time goes (one 480x270 frame, AA 5 samples)",
        "",
        "| candidate | seconds (ms) | file (bytes) |",
        "|---|---|---|",
        *(f"| {name} | {_ms(s)} | {size or ''} |" for name, s, size in writes),
        "",
        *eevee_lines(eevee, args.eevee_findings),
        *findings_lines(runs, renders, writes),
        "",
        f"The bench took {seconds:.0f} s; load average at its end {os.getloadavg()[0]:.1f} "
        "(2 cores: above 1, another build was running beside it, and llvmpipe's threads "
        "share the cores with it).",
        "",
    ]
    return "\n".join(lines)


def eevee_lines(eevee, rounds: int) -> list[str]:
    if not eevee:
        return []
    return [
        "## EEVEE's own costs (160x90, 1 sample)",
        "",
        f"`--eevee-findings {rounds}`: the candidates take turns, {rounds} rounds after the "
        "shaders compiled; median seconds of `bpy.ops.render.render`. Not adopted: they "
        "change the picture (self-shadowing, ambient occlusion), and on a GPU they are "
        "cheap; a CPU render node uses Workbench.",
        "",
        "| candidate | render (s) |",
        "|---|---|",
        *(f"| {name} | {seconds:.2f} |" for name, seconds in eevee),
        "",
    ]


def r_depsgraph(renders) -> float:
    """The median depsgraph seconds of the side by side's adopted configuration."""
    return next(d for name, _, d in renders if name == "AA off (one sample): adopted")


FLAT = "AA off, flat lighting (changes the picture)"


def findings_lines(runs, renders, writes) -> list[str]:
    """The findings, their figures taken from this run's side by side."""
    r = {name: seconds for name, seconds, _ in renders}
    w = {name: seconds for name, seconds, _ in writes}
    size = {name: b for name, _, b in writes}
    off, eight = r["AA off (one sample): adopted"], r["AA 8 samples"]
    before = r["before: AA 8 samples, compositor and sequencer on"]
    fixed = r["AA off at 48x27 (the fixed cost)"]
    pipeline = r[f"{EMPTY} at 48x27"]
    fxaa = r["AA FXAA (one sample, a filter)"]
    per_sample = (eight - off) / 7
    post = r["AA off, compositor and sequencer on"] - off
    blender15 = w["Blender save_render PNG, compression 15 (before)"]
    blender0 = "Blender save_render PNG, compression 0"
    own = "pixels() + PNG here, zlib 1, atomic: adopted"
    readback = w["pixels() alone (Targa read-back)"]
    small = next(x for x in runs if x["engine"] == "workbench" and x["resolution"] == "480x270")
    after = small["depsgraph"] + small["render"] + small["write"]
    before_frame = r_depsgraph(renders) + before + blender15
    goal = "met" if after <= 0.080 else "not met in this run"
    return [
        "## Findings",
        "",
        f"- **Before and after**, a Workbench frame at 480x270 with the PNG written: before "
        f"(Workbench's defaults, 8 AA samples, compositor and sequencer on, Blender's PNG "
        f"writer) {_ms(before_frame)} ms, {1 / before_frame:.1f} fps; after (the Frames "
        f"table) {_ms(after)} ms, {small['fps']:.1f} fps. The goal, 80 ms: {goal}.",
        f"- **The fixed cost is the anti-aliasing samples.** Workbench draws the whole scene "
        f"once per AA sample and accumulates them; here every draw is llvmpipe rasterising "
        f"all of Lucy's bone meshes on the CPU. Its default, 8 samples, took {_ms(eight)} ms "
        f"against {_ms(off)} ms for one (AA off): about {_ms(per_sample)} ms a sample. The "
        f"render before (8 samples, compositor and sequencer on) took {_ms(before)} ms; the "
        f"adopted one {_ms(off)} ms, {before / off:.1f} times less. One sample is the "
        "program default (`ProgramOptions.samples=1`), the only setting near 80 ms a frame "
        "on this CPU. Its edges are not smoothed (alpha 0 or 255 at her outline); "
        "`samples` 5, 8, 11, 16 or 32 buy smooth edges at a draw each. FXAA (one sample "
        f"and a filter pass, {_ms(fxaa)} ms) costs about {(fxaa - off) / per_sample:.1f} "
        "draws' worth on llvmpipe, for a filter's guess at the edges where samples "
        "measure them: not offered.",
        f"- What is left at one sample is mostly fixed: the same render at 48x27, a "
        f"hundredth of the pixels, took {_ms(fixed)} ms of the {_ms(off)} ({fixed / off:.0%}): "
        "the operator, the render's own depsgraph (`render.render` evaluates a copy of the "
        "scene again, which Python cannot skip), the engine's set-up and its draw of every "
        f"object, and the Render Result. A scene with only a camera takes {_ms(pipeline)} "
        f"ms at 48x27 (the pipeline alone, {_ms(r[EMPTY + ' at 480x270'])} at 480x270); "
        "Lucy's 52 bone meshes and her armature are the rest: each object is a draw, and "
        "joining her meshes would be a change to the rig, not to the render.",
        f"- Compositor and sequencer on: {post * 1000:+.1f} ms at one sample, within the "
        "noise: off anyway, the picture is the render. `use_lock_interface`, "
        "`use_persistent_data` and one render thread against automatic are not kept: "
        "their differences in the table are the noise of a shared machine, as expected "
        "(Workbench keeps no render data, and draws through OpenGL, where llvmpipe has its "
        f"own threads). Flat lighting is cheaper ({_ms(r[FLAT])} ms) but changes the "
        "picture: not adopted.",
        f"- **The write.** Blender's PNG writer at its default compression 15 took "
        f"{_ms(blender15)} ms ({size['Blender save_render PNG, compression 15 (before)']} "
        f"bytes); reading the pixels back ({_ms(readback)} ms) and encoding the PNG here "
        f"(zlib level 1, the Up filter) and writing it atomically took {_ms(w[own])} ms "
        f"({size[own]} bytes), and the pixels are then there for NDI too. Blender's "
        f"compression 0 took {_ms(w[blender0])} ms for a file "
        f"{size[blender0] / size[own]:.0f} times bigger. Blender's writer also creates "
        "missing folders and returns without an error from a short write (a full disk), "
        "so the frame could not be written safely through it anyway. Date, time and frame "
        "metadata cost nothing measurable but make two nodes' files differ: off. "
        f"`write_still` added {_ms(w['write_still=True, less the same render without it'])} "
        "ms to a render.",
        "- The read-back (`ProgramRenderer.pixels`) is Blender writing the Render Result as "
        "an uncompressed Targa into a folder in memory and numpy reading it: the Render "
        "Result's pixels are not readable from Python in a headless Blender. Once per "
        "render, shared by the PNG and NDI.",
        "- The view layer's depsgraph evaluation of a new pose is a few ms.",
        "- EEVEE on llvmpipe costs seconds a frame at any size (its first frame in a "
        "process compiles the shaders): a render node on a CPU uses Workbench.",
    ]


if __name__ == "__main__":
    sys.exit(main())
