#!/usr/bin/env python3
"""irrcache's CPU path tracer against Mitsuba 3 (llvm_ad_rgb), side by side: the driver of
scripts/bench-vs-mitsuba.sh (which sets up the venv and DRJIT_LIBLLVM_PATH, then runs this).

For each scene: load it into Mitsuba once (scripts/mitsuba_scene.py), then `--rounds` rounds of
[Mitsuba render, irrcache render] (A B A B ...) at equal resolution, spp, depth and thread count.
Timed: Mitsuba's `mi.render` + evaluation of the image (wall clock), minus the LLVM compilation that
Dr.Jit's kernel history reports for it (reported separately; a warm-up render at 1 spp compiles the
kernel first); irrcache's `--stats` `pt.seconds_render` (scene load and BVH build excluded).
Samples/s = width x height x spp / render seconds, for both.  Every round uses its own seed.
Image agreement: image means (per channel, irrcache relative to Mitsuba, with the round-to-round
standard error), linear PSNR (metrics.rs: clamped to [0,1], peak 1) of irrcache against Mitsuba at
equal spp, and the same PSNR between two Mitsuba rounds (the noise floor a perfect match would reach).
Embree: irrcache always builds its Embree scene ROBUST (watertight: no lost hits on shared sloped edges);
Mitsuba's default is not (`embree_use_robust_intersections` false). `--mitsuba-embree` picks Mitsuba's: `robust`
(equal settings, the headline ratio), `default`, or `both` (each round renders both, robust first; the table gives
the ratio against each).
Writes OUT/bench-vs-mitsuba.json, the EXRs of every render, and prints a markdown table.
"""

import argparse
import datetime
import json
import math
import os
import platform
import resource
import subprocess
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
import mitsuba_scene as ms  # noqa: E402

SHARED = os.environ.get("IRRCACHE_SCENES", "/work/shared/scenes")
SCENES = {
    "cornell": os.path.join(ROOT, "fixtures", "cornell-box", "cornell-box.gltf"),
    "sponza": os.path.join(SHARED, "dabrovic-sponza", "sponza-notex.glb"),
    "sibenik": os.path.join(SHARED, "sibenik", "sibenik-notex.glb"),
}
# (width, spp): the Cornell setting; Sponza/Sibenik sized to about a minute per render
FULL = {"cornell": (256, 1024), "sponza": (480, 512), "sibenik": (480, 512)}
QUICK = {"cornell": (128, 128), "sponza": (240, 32), "sibenik": (240, 32)}


def psnr_linear(a, b):
    mse = float(np.mean((np.clip(np.nan_to_num(a), 0, 1) - np.clip(np.nan_to_num(b), 0, 1)) ** 2))
    return float("inf") if mse <= 0 else 10 * math.log10(1.0 / mse)


def read_exr(mi, path):
    bmp = mi.Bitmap(path)
    names = [bmp.struct_()[i].name for i in range(bmp.channel_count())]
    arr = np.array(bmp, dtype=np.float64)
    return np.stack([arr[:, :, names.index(c)] for c in "RGB"], axis=2)


def cpu_seconds():
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def child_cpu_seconds():
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def mitsuba_render(mi, dr, scene, spp, seed):
    """(image, wall s, compile s, cpu s) of one mi.render, evaluated."""
    dr.kernel_history_clear() if hasattr(dr, "kernel_history_clear") else dr.kernel_history()
    c0, t0 = cpu_seconds(), time.perf_counter()
    img = mi.render(scene, seed=seed, spp=spp)
    dr.eval(img)
    dr.sync_thread()
    wall = time.perf_counter() - t0
    cpu = cpu_seconds() - c0
    hist = dr.kernel_history()
    compile_ms = sum(k.get("backend_time", 0.0) + k.get("codegen_time", 0.0) for k in hist)
    jit = [k for k in hist if str(k.get("type")).endswith("JIT")]
    exec_ms = sum(k.get("execution_time", 0.0) for k in hist)
    return (np.array(img, dtype=np.float64)[:, :, :3], wall, compile_ms / 1000.0, cpu,
            dict(kernels=len(jit), cache_hits=sum(int(k.get("cache_hit", 0)) for k in jit),
                 execution_s=exec_ms / 1000.0))


def irrcache_render(args, path, camera, width, height, spp, seed, out_exr, stats_path):
    cmd = [args.irrcache, "render", path, "--method", "pt", "--backend", "cpu", "--threads", str(args.threads),
           "--width", str(width), "--height", str(height), "--spp", str(spp), "--seed", str(seed),
           "--set", f"pt.max_diffuse_bounces={args.max_diffuse_bounces}",
           "--set", f"pt.stratified={'true' if args.irrcache_sampler == 'stratified' else 'false'}",
           "--camera", camera, "-o", out_exr, "--stats", stats_path, "-q"]
    c0, t0 = child_cpu_seconds(), time.perf_counter()
    subprocess.run(cmd, check=True)
    wall = time.perf_counter() - t0
    with open(stats_path) as f:
        st = json.load(f)
    return st, wall, child_cpu_seconds() - c0, cmd


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", help="output folder (JSON, EXRs)")
    ap.add_argument("--scenes", default="cornell,sponza,sibenik",
                    help="comma list of cornell, sponza, sibenik or glTF paths")
    ap.add_argument("--width", type=int, help="image width (height from the camera's aspect ratio); "
                    "default per scene: cornell 256, sponza/sibenik 480 (--quick: 128 / 240)")
    ap.add_argument("--spp", type=int, help="samples per pixel (default: cornell 1024, sponza/sibenik 512; "
                    "--quick: 128 / 32)")
    ap.add_argument("--rounds", type=int, default=2, help="interleaved rounds A B A B (>= 2 for the noise floor)")
    ap.add_argument("--quick", action="store_true", help="small settings: a smoke run of a few minutes")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--max-diffuse-bounces", type=int, default=2,
                    help="irrcache --set pt.max_diffuse_bounces=N; Mitsuba max_depth N + 2")
    ap.add_argument("--irrcache", default=os.path.join(ROOT, "target", "release", "irrcache"))
    ap.add_argument("--irrcache-sampler", default="independent", choices=["independent", "stratified"],
                    help="irrcache pt.stratified: stratified or independent (Mitsuba uses `independent`)")
    ap.add_argument("--samples-per-pass", type=int, default=0,
                    help="Mitsuba path samples_per_pass (0: all spp in one pass, Mitsuba's default)")
    ap.add_argument("--no-light-weights", action="store_true",
                    help="Mitsuba's default uniform emitter selection instead of irrcache's power weights")
    ap.add_argument("--glossy", default="diffuse", choices=["diffuse", "roughplastic"],
                    help="Mitsuba stand-in for irrcache's glossy dielectric (mitsuba_scene.bsdf_dict)")
    ap.add_argument("--seed", type=int, default=1, help="seed of round 1 (round k: seed + k - 1)")
    ap.add_argument("--mitsuba-embree", default="both", choices=["robust", "default", "both"],
                    help="Mitsuba's Embree triangle tests: robust (as irrcache's), Mitsuba's default, or both")
    args = ap.parse_args()
    assert args.rounds >= 1
    assert os.access(args.irrcache, os.X_OK), f"irrcache binary not found: {args.irrcache} (cargo build --release)"
    os.makedirs(args.out, exist_ok=True)

    import drjit as dr
    import mitsuba as mi
    mi.set_variant("llvm_ad_rgb")
    dr.set_thread_count(args.threads)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    irr_version = subprocess.run([args.irrcache, "--version"], capture_output=True, text=True).stdout.strip()
    max_depth = args.max_diffuse_bounces + 2
    rr_depth = 3   # irrcache's rr_start (PtParams default 3, not a CLI flag): see BENCHMARKS.md
    print(f"# Mitsuba {mi.__version__} (drjit {dr.__version__}) {mi.variant()}, {irr_version}, "
          f"{args.threads} threads, path max_depth {max_depth} rr_depth {rr_depth}, "
          f"irrcache --set pt.max_diffuse_bounces={args.max_diffuse_bounces} (pt.stratified: {args.irrcache_sampler})",
          flush=True)

    results = []
    for name in args.scenes.split(","):
        path = SCENES.get(name, name)
        key = name if name in SCENES else os.path.splitext(os.path.basename(name))[0]
        dw, dspp = (QUICK if args.quick else FULL).get(key, (256, 64) if not args.quick else (128, 8))
        width, spp = args.width or dw, args.spp or dspp
        t0 = time.perf_counter()
        desc = ms.describe(path)
        height = ms.height_for(desc["camera"], width)
        modes = {"robust": [True], "default": [False], "both": [True, False]}[args.mitsuba_embree]
        scenes = {}
        for robust in modes:
            scenes[robust], info = ms.build_scene(mi, desc, width, height, max_depth, rr_depth, spp=spp,
                                                  samples_per_pass=args.samples_per_pass or None,
                                                  light_weights_on=not args.no_light_weights, glossy=args.glossy,
                                                  robust=robust)
        scene = scenes[modes[0]]
        cam_err = ms.check_camera(mi, scene, desc["camera"], width, height)
        load_s = time.perf_counter() - t0
        # warm-up: compiles the render kernel (its hash does not depend on spp or seed)
        for s_ in scenes.values():
            _, warm_s, warm_compile, _, _ = mitsuba_render(mi, dr, s_, 1, 0)
        print(f"## {key}: {desc['triangles']} triangles, camera {desc['camera']['name']}, {width}x{height}, "
              f"{spp} spp; Mitsuba load {load_s:.1f} s, warm-up {warm_s:.1f} s (compile {warm_compile:.1f} s); "
              f"camera dir err {cam_err:.1e}" + (f"; approximated: {info['approximations']}"
                                                  if info["approximations"] else ""), flush=True)
        rounds, m_imgs, i_imgs = [], [], []
        for r in range(args.rounds):
            seed = args.seed + r
            img, wall, comp, cpu, kinfo = mitsuba_render(mi, dr, scene, spp, seed)
            m_exr = os.path.join(args.out, f"{key}-mitsuba-r{r + 1}.exr")
            mi.Bitmap(np.ascontiguousarray(img, dtype=np.float32), mi.Bitmap.PixelFormat.RGB).write(m_exr)
            m_s = wall - comp
            other = None
            if len(modes) > 1:
                # the same seed through Mitsuba's default (non-robust) Embree scene
                _, o_wall, o_comp, _, _ = mitsuba_render(mi, dr, scenes[modes[1]], spp, seed)
                other = o_wall - o_comp
            i_exr = os.path.join(args.out, f"{key}-irrcache-r{r + 1}.exr")
            st, i_wall, i_cpu, cmd = irrcache_render(args, path, desc["camera"]["name"], width, height, spp,
                                                      seed, i_exr, os.path.join(args.out, f"{key}-irrcache-r{r + 1}.json"))
            pt = st["pt"]
            assert (pt["width"], pt["height"], pt["spp_min"], pt["spp_max"]) == (width, height, spp, spp)
            iimg = read_exr(mi, i_exr)
            m_imgs.append(img)
            i_imgs.append(iimg)
            n = width * height * spp
            row = dict(round=r + 1, seed=seed,
                       mitsuba=dict(seconds=m_s, samples_per_second=n / m_s, wall_s=wall, compile_s=comp,
                                    cpu_s=cpu, cpu_per_wall=cpu / wall, **kinfo, exr=os.path.basename(m_exr)),
                       irrcache=dict(seconds=pt["seconds_render"], samples_per_second=pt["samples_per_second"],
                                     process_wall_s=i_wall, process_cpu_s=i_cpu, rays_total=pt["rays_total"],
                                     rays_per_second=pt["rays_per_second"], threads=pt["threads"],
                                     exr=os.path.basename(i_exr)))
            row["mitsuba"]["embree_robust"] = modes[0]
            row["ratio"] = row["irrcache"]["samples_per_second"] / row["mitsuba"]["samples_per_second"]
            if other is not None:
                row["mitsuba_default_embree"] = dict(seconds=other, samples_per_second=n / other)
                row["ratio_default_embree"] = other / pt["seconds_render"]
            rounds.append(row)
            print(f"  round {r + 1}: Mitsuba {m_s:.2f} s ({n / m_s / 1e6:.3f} M samples/s, cpu/wall "
                  f"{cpu / wall:.2f}, compile {comp:.2f} s), irrcache {pt['seconds_render']:.2f} s "
                  f"({pt['samples_per_second'] / 1e6:.3f} M samples/s), ratio {row['ratio']:.2f}"
                  + (f"; Mitsuba with its default (non-robust) Embree {other:.2f} s, ratio "
                     f"{row['ratio_default_embree']:.2f}" if other is not None else ""), flush=True)
        M, I = np.stack(m_imgs), np.stack(i_imgs)
        mm, im = M.mean(axis=(1, 2)), I.mean(axis=(1, 2))          # (rounds, 3) image means
        m_mean, i_mean = mm.mean(0), im.mean(0)
        k = args.rounds
        se = (np.sqrt(mm.var(0, ddof=1) / k + im.var(0, ddof=1) / k) if k > 1 else np.full(3, np.nan))
        rel = i_mean / np.maximum(m_mean, 1e-12) - 1
        agree = dict(
            mean_rgb_mitsuba=m_mean.tolist(), mean_rgb_irrcache=i_mean.tolist(),
            rel_diff_rgb=rel.tolist(),
            rel_diff_luminance=ms.luminance(i_mean) / max(ms.luminance(m_mean), 1e-12) - 1,
            z_rgb=((i_mean - m_mean) / se).tolist() if k > 1 else None,
            psnr_irrcache_vs_mitsuba_per_round=[psnr_linear(I[j], M[j]) for j in range(k)],
            psnr_mitsuba_vs_mitsuba=[psnr_linear(M[j], M[j + 1]) for j in range(k - 1)],
            psnr_irrcache_vs_irrcache=[psnr_linear(I[j], I[j + 1]) for j in range(k - 1)],
            psnr_mean_irrcache_vs_mean_mitsuba=psnr_linear(I.mean(0), M.mean(0)))
        # a mismatch: image means more than 3 % apart and more than 3 standard errors (not just noise)
        significant = k < 2 or bool(np.nanmax(np.abs((i_mean - m_mean) / se)) > 3)
        agree["ok"] = bool(abs(agree["rel_diff_luminance"]) < 0.03 or not significant)
        ms_s = [x["mitsuba"]["seconds"] for x in rounds]
        ir_s = [x["irrcache"]["seconds"] for x in rounds]
        n = width * height * spp
        res = dict(scene=key, path=os.path.relpath(path, ROOT) if path.startswith(ROOT) else path,
                   triangles=desc["triangles"], camera=desc["camera"]["name"], width=width, height=height,
                   spp=spp, mitsuba_load_s=load_s, mitsuba_warmup_s=warm_s, mitsuba_warmup_compile_s=warm_compile,
                   camera_dir_error=cam_err, approximations=info["approximations"],
                   light_weights=info["light_weights"], rounds=rounds,
                   mitsuba_seconds_median=float(np.median(ms_s)), irrcache_seconds_median=float(np.median(ir_s)),
                   mitsuba_samples_per_second=n / float(np.median(ms_s)),
                   irrcache_samples_per_second=n / float(np.median(ir_s)),
                   ratios=[x["ratio"] for x in rounds], agreement=agree,
                   irrcache_command=" ".join(cmd))
        res["ratio_median"] = res["irrcache_samples_per_second"] / res["mitsuba_samples_per_second"]
        res["mitsuba_embree_robust"] = modes[0]
        if len(modes) > 1:
            od = [x["mitsuba_default_embree"]["seconds"] for x in rounds]
            res["mitsuba_default_embree_seconds_median"] = float(np.median(od))
            res["ratio_median_default_embree"] = float(np.median(od)) / float(np.median(ir_s))
        results.append(res)
        p = agree["psnr_irrcache_vs_mitsuba_per_round"]
        print(f"  images: mean RGB Mitsuba {np.round(m_mean, 4).tolist()} irrcache {np.round(i_mean, 4).tolist()} "
              f"(luminance {100 * agree['rel_diff_luminance']:+.2f} %, z {np.round(agree['z_rgb'], 1).tolist() if k > 1 else '-'}); "
              f"PSNR irrcache vs Mitsuba {np.mean(p):.2f} dB, Mitsuba vs Mitsuba "
              f"{np.mean(agree['psnr_mitsuba_vs_mitsuba']) if k > 1 else float('nan'):.2f} dB"
              + ("" if agree["ok"] else "  ** MISMATCH: image means differ by more than 3 % (and 3 standard errors) **"), flush=True)
        del scene

    doc = dict(
        date=datetime.datetime.now().isoformat(timespec="seconds"), host=platform.node(),
        machine=platform.processor() or platform.machine(), cpus=os.cpu_count(),
        loadavg_at_end=os.getloadavg(),
        mitsuba=dict(version=mi.__version__, drjit=dr.__version__, variant=mi.variant(),
                     integrator=f"path max_depth {max_depth} rr_depth {rr_depth} hide_emitters false",
                     embree=args.mitsuba_embree,
                     sampler="independent", rfilter="box", threads=args.threads,
                     samples_per_pass=args.samples_per_pass or "all",
                     emitter_selection="uniform" if args.no_light_weights else "sampling_weight = irrcache's power",
                     glossy_dielectric=args.glossy),
        irrcache=dict(version=irr_version, binary=args.irrcache, sampler=args.irrcache_sampler,
                      max_diffuse_bounces=args.max_diffuse_bounces, rr_start=3, threads=args.threads),
        settings=dict(rounds=args.rounds, quick=args.quick, seed=args.seed),
        results=results)
    jpath = os.path.join(args.out, "bench-vs-mitsuba.json")
    with open(jpath, "w") as f:
        json.dump(doc, f, indent=1)
        f.write("\n")
    print()
    print("| scene | resolution | spp | Mitsuba s | Mitsuba samples/s | irrcache s | irrcache samples/s "
          "| irrcache / Mitsuba | mean luminance diff | PSNR irrcache vs Mitsuba (Mitsuba vs Mitsuba) "
          "| Mitsuba s, default Embree | irrcache / Mitsuba, default Embree |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    def secs(r, who):
        return " / ".join(f"{x[who]['seconds']:.1f}" for x in r["rounds"])

    for r in results:
        a = r["agreement"]
        mm_ = a["psnr_mitsuba_vs_mitsuba"]
        print(f"| {r['scene']} | {r['width']}×{r['height']} | {r['spp']} | "
              f"{secs(r, 'mitsuba')} | "
              f"{r['mitsuba_samples_per_second'] / 1e6:.3f} M | "
              f"{secs(r, 'irrcache')} | "
              f"{r['irrcache_samples_per_second'] / 1e6:.3f} M | "
              f"**{r['ratio_median']:.2f}×** ({' / '.join(f'{x:.2f}' for x in r['ratios'])}) | "
              f"{100 * a['rel_diff_luminance']:+.2f} % | "
              f"{np.mean(a['psnr_irrcache_vs_mitsuba_per_round']):.1f} dB "
              f"({np.mean(mm_) if mm_ else float('nan'):.1f} dB) | "
              + (secs(r, "mitsuba_default_embree") + f" | {r['ratio_median_default_embree']:.2f}× |"
                 if "ratio_median_default_embree" in r else "- | - |"))
    print(f"\n{jpath}")
    return 0 if all(r["agreement"]["ok"] for r in results) else 3


if __name__ == "__main__":
    sys.exit(main())
