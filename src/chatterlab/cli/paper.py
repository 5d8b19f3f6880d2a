"""``chatterlab paper``: reproduce the paper on the built-in cross slide and write the report.

Writes into ``--out`` (default ``results``): ``report.html`` (self-contained; interactive figures
when plotly, the extra ``web``, is installed, else static PNG — said on the last line), each figure as
PNG and SVG, the data as CSV and ``summary.json``.  Everything is written into a temporary folder
next to ``--out`` that replaces it at the end, so a failed run leaves the previous results intact;
an existing ``--out`` is replaced only when it is an earlier chatterlab output (or empty).
"""

from __future__ import annotations

from pathlib import Path

from chatterlab.cli._common import file_options, json_text


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "paper",
        help="reproduce the paper (Table V, Figs. 6-9, b_lim,min) on the built-in cross slide",
        description="Run the paper's analyses on the built-in cross slide and write report.html, figures, CSV and summary.json.",
    )
    p.add_argument("--out", default="results", metavar="DIR", help="output folder (default: results)")
    p.add_argument("--model", metavar="FILE", help="a cross-slide model file to use instead of the built-in one")
    p.add_argument(
        "--quick",
        action="store_true",
        help="coarser grids and shorter sweeps (a smoke test; the numbers of b_lim,min stay exact)",
    )
    p.add_argument(
        "--static-report",
        action="store_true",
        help="report.html with static PNG figures, without Plotly.js (5 MB smaller; the default when plotly is not installed)",
    )
    file_options(p, inputs=("--model",), outputs={"--out": "folder"})
    p.set_defaults(run=run)


def _csv(path: Path, header: str, columns: list) -> None:
    import numpy as np

    np.savetxt(path, np.column_stack(columns), delimiter=",", header=header, comments="", fmt="%.9g")


def _write_data(folder: Path, results) -> None:
    import numpy as np

    t = results.table_v
    _csv(
        folder / "table_v.csv",
        "mode,measured_freq_hz,measured_damping,paper_freq_hz,paper_damping,freq_hz,damping",
        [
            np.arange(1, len(t["freq_hz"]) + 1),
            t["measured_freq_hz"],
            t["measured_damping"],
            t["paper_freq_hz"],
            t["paper_damping"],
            t["freq_hz"],
            t["damping"],
        ],
    )
    for d in ("u", "v", "w"):
        h, h0 = results.inertance[d], results.inertance[f"{d} (no drives)"]
        # The swept-sine estimate (drives coupled) lives at its FFT bins (≈ 0.27 Hz apart): linearly
        # interpolated onto the direct FRF's frequencies, empty outside the band it covers well.
        est = results.swept_sine[d]
        hs = est.values[0, 0]
        re_s = np.interp(results.freq_hz, est.freq_hz, hs.real, left=np.nan, right=np.nan)
        im_s = np.interp(results.freq_hz, est.freq_hz, hs.imag, left=np.nan, right=np.nan)
        _csv(
            folder / f"inertance_{d}.csv",
            "freq_hz,re_drives,im_drives,re_rotors_held,im_rotors_held,re_swept_sine,im_swept_sine",
            [results.freq_hz, h.real, h.imag, h0.real, h0.imag, re_s, im_s],
        )
    for (op, with_drive), diagram in results.lobes.items():
        diagram.to_csv(folder / f"lobes_{op}_{'drives' if with_drive else 'rotors_held'}.csv")
    _csv(
        folder / "delta_sensitivity.csv",
        "delta_n_s_per_m3,b_lim_min_grooving_m,b_lim_min_turning_m",
        [results.delta, results.delta_b_lim_m["grooving"], results.delta_b_lim_m["turning"]],
    )
    for axis, op in (("U", "grooving"), ("W", "turning")):
        _csv(
            folder / f"stroke_{axis}.csv",
            f"nut_distance_mm,b_lim_min_{op}_m",
            [results.stroke_mm[axis], results.stroke_b_lim_m[axis]],
        )


def _print_summary(s: dict, out: Path, *, interactive: bool, asked_static: bool) -> None:
    print("chatterlab paper — the cross slide of Ondrášek")
    print(f"{'mode':<10}{'paper f [Hz]':>14}{'f [Hz]':>10}{'paper ζ [%]':>13}{'ζ [%]':>8}")
    for i, (fp, f, zp, z) in enumerate(
        zip(
            s["paper_natural_frequencies_hz"],
            s["natural_frequencies_hz"],
            s["paper_damping_ratios"],
            s["damping_ratios"],
        )
    ):
        print(f"{i + 1:<10}{fp:>14.1f}{f:>10.1f}{100 * zp:>13.1f}{100 * z:>8.2f}")
    print(
        f"grooving b_lim,min: {1e3 * s['b_lim_min_grooving_m']:.2f} mm (paper {1e3 * s['paper_b_lim_min_grooving_m']:.1f} mm); "
        f"rotors held {1e3 * s['b_lim_min_grooving_no_drives_m']:.2f} mm"
    )
    print(
        f"turning  b_lim,min: {1e3 * s['b_lim_min_turning_m']:.2f} mm; rotors held {1e3 * s['b_lim_min_turning_no_drives_m']:.2f} mm"
    )
    print(f"DOF: {s['dof_count']} (paper {s['paper_dof_count']})")
    if interactive:
        kind = "interactive figures"
    elif asked_static:
        kind = "static figures"
    else:
        kind = "static figures: plotly is not installed; pip install 'chatterlab[web]' for interactive ones"
    print(f"report: {out / 'report.html'} ({kind})")


def run(args) -> int:
    import numpy as np

    from chatterlab.models import cross_slide
    from chatterlab.models.paper import paper_results
    from chatterlab.report import interactive, write_report
    from chatterlab.report.figures import all_figures, save_figures

    args.progress("building the model")
    model = cross_slide(path=args.model) if args.model else cross_slide()
    if args.quick:
        results = paper_results(
            model, n_freq=120, n_speeds=60, delta=np.logspace(9.0, 11.0, 3), n_stroke=3, progress=args.progress
        )
    else:
        results = paper_results(model, progress=args.progress)
    args.progress("drawing the figures and writing the report")
    folder = args.outputs.folder("--out")
    pngs = save_figures(all_figures(results), folder)
    _write_data(folder, results)
    summary = results.summary()
    (folder / "summary.json").write_text(json_text(summary), encoding="utf-8")
    interactive_figures = not args.static_report and interactive.available()
    write_report(folder / "report.html", results, pngs=pngs, interactive_figures=interactive_figures)
    _print_summary(summary, Path(args.out), interactive=interactive_figures, asked_static=args.static_report)
    return 0
