"""Command-line interface ``shimmy``: models, sweep, and the subcommands of app.commands.*.

Edge units: speeds in km/h, angles in degrees (``caster_deg``); values given with ``--set`` use
the parameter's edge name and unit as listed by ``shimmy models``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
import threading

from app.ranges import parse_range
from dynamics import ParameterError, ShimmyError, broken_models, get_model, list_models
from dynamics.registry import DEFAULT_MODEL

__all__ = ["main", "build_parser"]


def _overrides(items: list[str] | None) -> dict[str, float]:
    out: dict[str, float] = {}
    for item in items or []:
        if "=" not in item:
            raise ParameterError(item, "use NAME=VALUE (e.g. caster_deg=2.0)")
        name, value = item.split("=", 1)
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise ParameterError(name.strip(), f"not a number: {value!r}") from None
    return out


def _mu(text: str | None) -> list[float] | None:
    if text is None:
        return None
    try:
        return [float(t) for t in text.split(",")]
    except ValueError:
        raise ParameterError("mu", f"not a number list: {text!r}") from None


class _Progress:
    """tqdm bar on stderr (auto-disabled when stderr is not a terminal): the phase (what is
    being done), percent, elapsed and estimated time left; redrawn every second by a
    background thread so the elapsed time never stops while a long step runs."""

    def __init__(self, desc: str, enabled: bool | None = None, refresh_s: float = 1.0) -> None:
        from tqdm import tqdm

        disable = None if enabled is None else not enabled
        fmt = "{desc}: {percentage:3.0f}%|{bar}| [{elapsed} elapsed, {remaining} left]"
        self._bar = tqdm(total=100, desc=desc, file=sys.stderr, disable=disable, bar_format=fmt)
        self._desc = desc
        self._last = 0.0
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = None
        if not self._bar.disable:
            self._thread = threading.Thread(target=self._tick, args=(refresh_s,), daemon=True)
            self._thread.start()

    def _tick(self, every: float) -> None:
        while not self._stop.wait(every):
            with self._lock:
                self._bar.refresh()

    def __call__(self, fraction: float, phase: str | None = None) -> None:
        pct = max(0.0, min(100.0, 100.0 * fraction))
        with self._lock:
            if phase:
                self._bar.set_description_str(f"{self._desc}: {phase}", refresh=False)
            self._bar.update(pct - self._last)
            self._last = pct

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
        self._bar.close()


def cmd_models(args: argparse.Namespace) -> int:
    for name in list_models():
        m = get_model(name)
        print(f"{name}: {m.title}")
        if args.verbose and m.presets:
            for pname, values in m.info()["presets"].items():
                vals = ", ".join(f"{k}={v:g}" for k, v in values.items()) or "reference values"
                print(f"  preset {pname}: {vals}")
        if args.verbose:
            for p in m.info()["parameters"]:
                print(
                    f"  {p['name']:<14} {p['default']:>12g} {p['unit']:<10} "
                    f"[{p['min']:g}, {p['max']:g}]  {p['description']}"
                )
    for b in broken_models():  # skipped plug-ins: reported, never fatal
        print(f"{b.name}: not loaded ({b.source}): {b.reason}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from dynamics.sweep import run_sweep

    model = get_model(args.model)
    ps = model.param_set(_overrides(args.set), preset=args.preset)
    speeds = parse_range(args.speeds, "speeds")
    excs = parse_range(args.excitations, "excitations")
    bar = _Progress("sweep", None if args.progress is None else args.progress)
    try:
        rep = run_sweep(model, ps, speeds, excs, mu=_mu(args.mu), progress=bar)
    finally:
        bar.close()
    if args.plot:
        from dynamics.plots import plot_sweep

        plot_sweep(rep, args.plot)
    if args.json:
        json.dump(rep.to_dict(), sys.stdout)
        sys.stdout.write("\n")
    else:
        _print_sweep(rep)
    return 0


def _print_sweep(rep) -> None:
    wheels = list(rep.amplitude_deg)
    head = "speed km/h " + " ".join(
        f"{w}@{a:g}°".rjust(12) for w in wheels for a in rep.excitations_deg
    )
    print(f"model {rep.model}, mu {rep.mu}, amplitude measure {rep.amplitude_measure} (deg)")
    print(head)
    for i, v in enumerate(rep.speeds_kmh):
        cells = []
        for w in wheels:
            for e in range(len(rep.excitations_deg)):
                a = rep.amplitude_deg[w][i][e]
                flag = "" if rep.converged[i][e] else "*"
                cells.append(("failed" if a is None else f"{a:.3f}{flag}").rjust(12))
        print(f"{v:10.2f} " + " ".join(cells))
    for axle, ivs in rep.protocol_coexistence_kmh.items():
        txt = ", ".join(f"{lo:g}-{hi:g}" for lo, hi in ivs) or "none"
        print(f"{axle}: protocol coexistence {txt} km/h; max swing {rep.max_swing_deg[axle]:.3f}°")
    if any(not c for row in rep.converged for c in row):
        print("* not converged within the time cap")
    for f in rep.failures:
        print(f"failed: {f.speed_kmh:g} km/h, {f.excitation_deg:g}°: {f.reason}")


class _Help(argparse.RawDescriptionHelpFormatter):
    """--help shows each option's default (options without one, or off by default, show none)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        off = action.default is None or action.default is False
        if "%(default)" in text or off or action.default == argparse.SUPPRESS:
            return text
        if not action.option_strings:
            return text
        return f"{text} (default: %(default)s)"


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="shimmy", description="Shimmy design tool", formatter_class=_Help
    )
    sub = ap.add_subparsers(dest="command", required=True)

    m = sub.add_parser("models", help="list models and their parameters")
    m.add_argument("-v", "--verbose", action="store_true", help="show every parameter")
    m.set_defaults(func=cmd_models)

    s = sub.add_parser("sweep", help="amplitude vs speed for a list of initial excitations")
    _common(s)
    s.add_argument("--speeds", default="5:100:0.5", help="km/h: lo:hi:step or a,b,c")
    s.add_argument("--excitations", default="2,10", help="initial kingpin excitations (deg)")
    s.add_argument("--plot", help="write the bifurcation diagram to FILE.png or FILE.svg")
    s.set_defaults(func=cmd_sweep)
    for name in PLUGINS:
        try:
            mod = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            continue
        mod.register(sub, _common)
    for p in sub.choices.values():
        p.formatter_class = _Help
    return ap


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--model", default=DEFAULT_MODEL, help="model name (see: shimmy models)")
    p.add_argument(
        "--preset", help="named parameter set of the model (see: shimmy models -v), before --set"
    )
    p.add_argument("--mu", help="road adhesion: one value for all wheels or one per wheel")
    p.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="override a parameter (edge name and unit, e.g. caster_deg=2)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--progress",
        dest="progress",
        action="store_true",
        default=None,
        help="always show the progress bar on stderr",
    )
    g.add_argument("--no-progress", dest="progress", action="store_false")


#: Modules that add subcommands: each defines register(subparsers, add_common_options).
PLUGINS = (
    "app.commands.analyze",
    "app.commands.recommend",
    "app.commands.serve",
    "app.commands.trajectory",
    "app.commands.map",
    "app.commands.users",
    "app.commands.db",
    "app.commands.calibrate",
    "app.commands.measure",
)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ShimmyError as exc:
        print(f"shimmy: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
