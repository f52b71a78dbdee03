"""``tire-traction model``: the contact patch and traction curve of each deformation model,
printed like the paper's program screen (fig. 4) beside table 4, and the slip sweep the
program writes to a file.

With ``vehicle.kind: tractor`` in ``--params`` (docs/tractor.md) it also computes the tractor
(the wheel model of ``model.kind`` on each axle, weight transfer by fixed point, front slip
from the lead): its sweep over the rear slip is printed after the per-wheel one and written
to the JSON as ``vehicle_curve``; ``--plot`` draws the tractor-performance chart (pull and
tractive efficiency against slip, axle loads).  The per-wheel models keep ``tyre.load_kn``;
the tractor does not use it (its wheel loads come from the axle loads).
"""
from __future__ import annotations

import csv
import json
import math
import sys

import numpy as np

from ..config import (build_models, build_tractor, defaults, is_tractor,
                      model_parameters_from_file, to_si, validate, validate_vehicle,
                      vehicle_parameters_from_file)
from ..errors import ModelError, ParameterError
from ..model import MODEL_KINDS, SEMI_EMPIRICAL_KINDS, TractionModel
from ..model.contact import pressure_distribution
from ..model.paper import TABLE4
from .common import ArgumentParser, Number, Outputs, add_number, command, json_document

__all__ = ["main", "model_summary", "MAX_SWEEP_POINTS"]

#: the slip sweep has at most this many points (--slip-max / --slip-step + 1)
MAX_SWEEP_POINTS = 100_001
_SLIP = Number(float, 0.0, 1.0, lo_open=True, unit="(0-1 ratio)")

_ROWS = [
    ("contact_length_m", "Length of the contact patch, l_c [m]", "{:.4f}"),
    ("contact_width_m", "Width of the contact patch, l_w [m]", "{:.4f}"),
    ("deflection_m", "Tyre deflection, z_p [m]", "{:.4f}"),
    ("sinkage_m", "Sinkage depth, z_c [m]", "{:.4f}"),
    ("contact_area_m2", "Area of the contact surface, A [m^2]", "{:.4f}"),
    ("arc_radius_m", "Tyre (arc) radius, r_d [m]", "{:.4f}"),
    ("centre_angle_deg", "Centre angle of the patch, beta [deg]", "{:.3f}"),
    ("tau_max_kpa", "Maximum shear stress, tau_max [kPa]", "{:.2f}"),
]


def model_summary(model: TractionModel, slip) -> dict:
    """The JSON record of one model (keys as the model issue names them; SI forces).

    An empirical baseline (``model.contact is None``) has no contact-patch keys.
    """
    c = model.contact
    curve = model.curve(slip)
    if c is None:
        return {
            "rolling_resistance_n": float(model.rolling_resistance(0.0)),
            "wheel_numeric": model.wheel_numeric,
            "curve": _curve_rows(curve),
        }
    return {
        "contact_length_m": c.contact_length,
        "contact_width_m": c.contact_width,
        "contact_area_m2": c.area,
        "deflection_m": c.deflection,
        "sinkage_m": c.sinkage,
        "arc_radius_m": c.arc_radius,
        "centre_angle_deg": math.degrees(c.beta),
        "alpha_deg": math.degrees(c.alpha),
        "tau_max_kpa": c.tau_max / 1e3,
        "normal_pressure_kpa": c.mean_pressure / 1e3,
        "peak_pressure_kpa": c.peak_pressure / 1e3,
        "band_pressure_kpa": c.band_pressure / 1e3,
        "soil_reaction_n": c.soil_reaction,
        "volume_change_m3": c.volume_change,
        "rolling_resistance_n": float(model.rolling_resistance(0.0)),
        "wheel_numeric": model.wheel_numeric,
        "curve": _curve_rows(curve),
    }


def _curve_rows(curve) -> list:
    return [
        {"slip": float(s), "gross_traction_n": float(ft), "rolling_resistance_n": float(rr),
         "net_traction_n": float(fn), "efficiency": float(eta)}
        for s, ft, rr, fn, eta in zip(curve.slip, curve.gross_traction,
                                      curve.rolling_resistance, curve.net_traction,
                                      curve.efficiency)
    ]


def _parser() -> ArgumentParser:
    ap = ArgumentParser(
        prog="tire-traction model",
        description="Solve the contact patch and print table 4 and the slip sweep "
                    "(defaults: the paper's U-650 14.00-38 on sandy loam).")
    ap.add_argument("--params", metavar="FILE", help="ROS 2 params YAML (/**: ros__parameters:)")
    ap.add_argument("--deformation", choices=["constant", "elliptic", "both"], default="both",
                    help="semi-empirical deformation model(s) (default both); ignored when "
                         "--models is given")
    ap.add_argument("--models", metavar="LIST", default=None,
                    help="comma-separated models from " + ",".join(MODEL_KINDS)
                         + " (default constant,elliptic); brixius and wismer_luth are the "
                           "empirical baselines (docs/beyond.md): sweep only, no table 4")
    ap.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                    help="override one parameter, e.g. --set soil.k=60 (repeatable)")
    add_number(ap, "--slip-step", type=_SLIP, default=0.01, metavar="S",
               help=f"slip step of the sweep (default 0.01; at most {MAX_SWEEP_POINTS} "
                    "points: --slip-max / --slip-step + 1)")
    add_number(ap, "--slip-max", type=_SLIP, default=0.5, metavar="S",
               help="last slip of the sweep (default 0.5)")
    ap.add_argument("--json", metavar="FILE", help="write the results as JSON")
    ap.add_argument("--plot", metavar="PNG",
                    help="draw the curves to a PNG: the tractor-performance chart with "
                         "vehicle.kind: tractor (pull, tractive efficiency, axle loads "
                         "against slip), else net traction and efficiency per model")
    ap.add_argument("--csv", metavar="FILE", help="write the slip sweep as CSV")
    ap.add_argument("--pressure-csv", metavar="FILE",
                    help="write the pressure distribution over the patch (x, y, lug, band)")
    ap.add_argument("--force", action="store_true", help="overwrite existing output files")
    ap.add_argument("--quiet", action="store_true", help="no sweep table on stdout")
    return ap


def _parse_set(items) -> dict:
    out = {}
    for item in items:
        if "=" not in item:
            raise ParameterError(f"--set expects NAME=VALUE, got {item!r}")
        name, value = item.split("=", 1)
        try:
            out[name.strip()] = float(value)
        except ValueError:
            out[name.strip()] = value.strip()
    return out


@command("tire-traction model")
def main(argv=None) -> int:
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    outs = Outputs(args.force, {"--params": args.params})
    for opt in ("json", "csv", "pressure_csv"):
        outs.file("--" + opt.replace("_", "-"), getattr(args, opt))
    outs.file("--plot", args.plot, plot=True)
    n_points = math.floor(args.slip_max / args.slip_step + 1e-9) + 1
    if n_points > MAX_SWEEP_POINTS:
        print(f"tire-traction model: error: --slip-max {args.slip_max:g} / --slip-step "
              f"{args.slip_step:g} gives {n_points} sweep points, more than "
              f"{MAX_SWEEP_POINTS}: use a larger --slip-step", file=sys.stderr)
        return 2
    outs.check()
    with outs:
        return _run(args, outs)


def _run(args, outs) -> int:
    try:
        params = defaults()
        vehicle = {}
        if args.params:   # a node params file (config/u650_sandy_loam.yaml) works too
            params.update(model_parameters_from_file(args.params))
            vehicle = vehicle_parameters_from_file(args.params)
        sets = _parse_set(args.set)
        params.update({k: v for k, v in sets.items() if not _is_vehicle(k)})
        vehicle.update({k: (v.lower() == "true" if isinstance(v, str)
                            and v.lower() in ("true", "false") else v)
                        for k, v in sets.items() if _is_vehicle(k)})
        params = validate(params)
        vehicle = validate_vehicle(vehicle)
        if args.models is not None:
            kinds = tuple(dict.fromkeys(k.strip() for k in args.models.split(",") if k.strip()))
            bad = [k for k in kinds if k not in MODEL_KINDS]
            if bad or not kinds:
                raise ParameterError(f"--models: unknown model(s) {', '.join(bad) or '(none)'}: "
                                     f"choose from {', '.join(MODEL_KINDS)}", "--models")
        else:
            kinds = SEMI_EMPIRICAL_KINDS if args.deformation == "both" else (args.deformation,)
        si = to_si(params)
        models = build_models(params, kinds)
        tractor = build_tractor(params, vehicle) if is_tractor(vehicle) else None
        slip = np.round(np.arange(0.0, args.slip_max + 1e-9, args.slip_step), 10)
        vcurve = tractor.curve(slip) if tractor is not None else None
    except (ParameterError, ModelError) as exc:
        print(f"tire-traction model: error: {exc}", file=sys.stderr)
        return 2
    outs.reserve()
    summaries = {k: model_summary(m, slip) for k, m in models.items()}
    _print_report(models, summaries, params, quiet=args.quiet)
    if tractor is not None:
        _print_tractor(tractor, vcurve, vehicle, quiet=args.quiet)
    if args.json:
        doc = {"parameters": params, "models": summaries}
        if tractor is not None:
            doc["vehicle"] = _vehicle_summary(tractor, vehicle)
            doc["vehicle_curve"] = vcurve.rows()
        outs.write_text("--json", json.dumps(json_document("model", doc), indent=2))
    if args.plot:
        with outs.writing("--plot") as path:
            _plot(path, models, slip, tractor, vcurve)
    if args.csv:
        with outs.open("--csv", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["model", "slip", "gross_traction_n", "rolling_resistance_n",
                        "net_traction_n", "efficiency"])
            for k, summ in summaries.items():
                for row in summ["curve"]:
                    w.writerow([k, f"{row['slip']:.4f}", f"{row['gross_traction_n']:.3f}",
                                f"{row['rolling_resistance_n']:.3f}",
                                f"{row['net_traction_n']:.3f}", f"{row['efficiency']:.5f}"])
    if args.pressure_csv:
        with outs.open("--pressure-csv", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["model", "x_m", "y_m", "sinkage_m", "lug_pressure_kpa",
                        "band_pressure_kpa"])
            for k, m in models.items():
                if m.contact is None:       # empirical baseline: no contact patch
                    continue
                d = pressure_distribution(m.contact, si)
                for i, x in enumerate(d["x"]):
                    for j, y in enumerate(d["y"]):
                        w.writerow([k, f"{x:.4f}", f"{y:.4f}", f"{d['sinkage'][i]:.5f}",
                                    f"{d['lug_pressure'][i, j] / 1e3:.3f}",
                                    f"{d['band_pressure'][i, j] / 1e3:.3f}"])
    outs.commit()
    return 0


def _is_vehicle(name: str) -> bool:
    return name.startswith(("vehicle.", "axle."))


def _vehicle_summary(tractor, vehicle) -> dict:
    """The JSON record of the tractor: parameters, static loads, load-table error."""
    v = tractor.vehicle
    return {
        "parameters": vehicle, "model": tractor.kind,
        "weight_n": v.weight, "transfer_ratio": v.transfer_ratio,
        "front_static_load_n": v.front.static_load, "rear_static_load_n": v.rear.static_load,
        "tyre_load_kn_used": False,
        "load_table": dict(tractor.table_error()),
        "note": "tyre.load_kn is not used by the tractor: its wheel loads come from the axle "
                "loads (static +- P h / L, over the wheels of the axle); the per-wheel models "
                "under 'models' keep tyre.load_kn",
    }


def _print_tractor(tractor, vc, vehicle, quiet=False) -> None:
    v = tractor.vehicle
    err = tractor.table_error()
    print()
    print(f"Tractor ({tractor.kind} on each axle; ASAE D497 method, docs/tractor.md): "
          f"L = {v.wheelbase:g} m, h = {v.hitch_height:g} m, front lead {v.front_lead:g}")
    for name in ("front", "rear"):
        a = v.axle(name)
        if not a.wheels:
            print(f"  {name}: no wheels on the ground")
            continue
        print(f"  {name}: static {a.static_load / 1e3:g} kN on {a.wheels} wheel(s) "
              f"({a.static_wheel_load / 1e3:.4g} kN each), "
              f"{'driven' if a.driven else 'undriven'}; load table {err[name]['nodes']} "
              f"nodes, interpolation error <= {err[name]['net_n']:.3g} N")
    print("  tyre.load_kn is NOT used here: the wheel loads come from the axle loads "
          "(static +- P h / L); the per-wheel sweep above uses it")
    if quiet:
        return
    print()
    print("Tractor sweep: rear slip, front slip, drawbar pull P [kN], tractive efficiency, "
          "axle loads [kN], axle net traction [kN]")
    print(f"{'slip %':>7} {'front %':>8} {'P':>8} {'TE':>6} {'W_front':>8} {'W_rear':>8} "
          f"{'NT_front':>9} {'NT_rear':>8}")
    for r in vc.rows():
        fs = r["front_slip"]
        print(f"{r['slip'] * 100:>7.1f} {('—' if fs != fs else f'{fs * 100:.1f}'):>8} "
              f"{r['drawbar_pull_n'] / 1e3:>8.3f} {r['tractive_efficiency']:>6.3f} "
              f"{r['front_load_n'] / 1e3:>8.3f} {r['rear_load_n'] / 1e3:>8.3f} "
              f"{r['front_net_traction_n'] / 1e3:>9.3f} {r['rear_net_traction_n'] / 1e3:>8.3f}")


def _plot(path, models, slip, tractor=None, vc=None) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    s = np.asarray(slip)
    if tractor is None:
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.5))
        for k, m in models.items():
            a1.plot(s * 100, np.asarray(m.net_traction(s)) / 1e3, label=k)
            a2.plot(s * 100, np.asarray(m.efficiency(s)), label=k)
        a1.set(xlabel="wheel slip [%]", ylabel="net traction [kN]", title="Net traction")
        a2.set(xlabel="wheel slip [%]", ylabel="traction efficiency [-]", ylim=(0, 1),
               title="Traction efficiency")
        axes = (a1, a2)
    else:
        fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(15, 4.5))
        a1.plot(s * 100, vc.drawbar_pull / 1e3, "k-", lw=2, label="drawbar pull P")
        for name, style in (("rear", "--"), ("front", ":")):
            if tractor.vehicle.axle(name).wheels:
                a1.plot(s * 100, vc.axles[name]["net_traction_n"] / 1e3, style,
                        label=f"{name} axle net traction")
        a1.set(xlabel="rear slip [%]", ylabel="force [kN]",
               title=f"Tractor ({tractor.kind}): drawbar pull")
        a2.plot(s * 100, vc.tractive_efficiency, "k-", lw=2, label="tractor TE")
        a2.set(xlabel="rear slip [%]", ylabel="tractive efficiency [-]", ylim=(0, 1),
               title="Tractive efficiency")
        a3.plot(s * 100, vc.rear_load / 1e3, "--", label="rear axle load")
        if tractor.vehicle.front.wheels:
            a3.plot(s * 100, vc.front_load / 1e3, ":", label="front axle load")
        a3.set(xlabel="rear slip [%]", ylabel="axle load [kN]",
               title="Dynamic axle loads (weight transfer)")
        axes = (a1, a2, a3)
    for a in axes:
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _print_report(models, summaries, params, quiet=False) -> None:
    all_kinds = list(models)
    kinds = [k for k in all_kinds if models[k].contact is not None]    # table 4: semi-empirical
    baselines = [k for k in all_kinds if models[k].contact is None]
    print("tire_traction model -- Roşca et al., semi-empirical tyre-soil traction")
    print(f"  load {params['tyre.load_kn']:g} kN, d = {params['tyre.outer_diameter_m']:g} m, "
          f"h = {params['tyre.section_height_m']:g} m, b = {params['tyre.contact_width_m']:g} m, "
          f"z_p = {params['tyre.deflection_m']:g} m, q_p = "
          f"{params['tyre.volume_stiffness_kn_m3']:g} kN/m^3, super ellipse "
          f"{params['tyre.super_ellipse_exponent']:g}")
    print(f"  soil k = {params['soil.k']:g} kPa/cm^n, n = {params['soil.n']:g}, "
          f"c = {params['soil.cohesion_kpa']:g} kPa, phi = {params['soil.friction_angle_deg']:g} "
          f"deg, K = {params['soil.shear_modulus_m']:g} m, CI = {params['soil.cone_index_kpa']:g} "
          f"kPa")
    print(f"  interpretation: constant dV = {params['model.constant_volume']}, tau_max = "
          f"{params['model.tau_max']}, shear = {params['model.shear']}, Bn width = "
          f"{params['model.bn_width']}, balance = {params['model.balance']} "
          f"(docs/model.md)")
    if baselines:
        print("  empirical baselines (docs/beyond.md): "
              + ", ".join(f"{k} ({'Bn' if k == 'brixius' else 'Cn'} = "
                          f"{models[k].wheel_numeric:.2f})" for k in baselines)
              + f"; CI = {params['soil.cone_index_kpa']:g} kPa")
    if kinds:
        _print_table4(kinds, summaries)
    if quiet:
        return
    kinds = all_kinds
    print()
    print("Slip sweep (the program's traction file): F_t, R_r, F_N [kN], efficiency [-]")
    head = f"{'slip %':>7}"
    for k in kinds:
        head += f" | {k + ' F_t':>13} {'R_r':>6} {'F_N':>6} {'eta':>6}"
    print(head)
    n = len(summaries[kinds[0]]["curve"])
    for i in range(n):
        row = summaries[kinds[0]]["curve"][i]
        line = f"{row['slip'] * 100:>7.1f}"
        for k in kinds:
            r = summaries[k]["curve"][i]
            line += (f" | {r['gross_traction_n'] / 1e3:>13.3f}"
                     f" {r['rolling_resistance_n'] / 1e3:>6.3f}"
                     f" {r['net_traction_n'] / 1e3:>6.3f} {r['efficiency']:>6.3f}")
        print(line)


def _print_table4(kinds, summaries) -> None:
    print()
    header = f"{'Table 4 item':<40}"
    for k in kinds:
        header += f"{k + ' (model)':>18}{'paper':>9}"
    print(header)
    for key, label, fmt in _ROWS:
        line = f"{label:<40}"
        for k in kinds:
            paper = TABLE4[key][SEMI_EMPIRICAL_KINDS.index(k)]
            line += f"{fmt.format(summaries[k][key]):>18}{paper:>9g}"
        print(line)
    for label, key, fmt in [("Normal pressure G/A [kPa]", "normal_pressure_kpa", "{:.2f}"),
                            ("Peak (lug) pressure k z_c^n [kPa]", "peak_pressure_kpa", "{:.2f}"),
                            ("Tread-band pressure [kPa]", "band_pressure_kpa", "{:.2f}"),
                            ("Soil reaction [kN]", "soil_reaction_n", "{:.3f}"),
                            ("Wheel numeric Bn (eq. 15)", "wheel_numeric", "{:.2f}")]:
        line = f"{label:<40}"
        for k in kinds:
            v = summaries[k][key] / (1e3 if key == "soil_reaction_n" else 1)
            line += f"{fmt.format(v):>18}{'':>9}"
        print(line)


if __name__ == "__main__":
    sys.exit(main())
