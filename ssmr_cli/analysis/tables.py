"""The paper's tables from the per-run metrics table: averages, improvements, layouts.

Data first (:func:`averages`, :func:`improvements` return tidy frames), layout second (a
:class:`Table` in the shape of Tables 3-7 and 9-10), rendering last (CSV, Markdown, LaTeX).
:func:`compare_printed` checks computed cells against values printed in a paper.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from decimal import ROUND_HALF_UP, Decimal, InvalidOperation
from pathlib import Path
from typing import Any

import pandas as pd

from ssmr_cli.errors import DataError
from ssmr_cli.runs.atomic import atomic_path, write_text

MANOEUVRE_ORDER: tuple[str, ...] = ("straight", "circular", "bow")
MANOEUVRE_TITLES: dict[str, str] = {
    "straight": "Straight-line", "circular": "Circular", "bow": "Bow-shape",
}
CONTROLLER_ORDER: tuple[str, ...] = ("smc", "smc-ss", "smc-ss-oracle", "smc-yd", "smc-yd-oracle")
CONTROLLER_TITLES: dict[str, str] = {"smc": "SMC", "smc-ss": "SMC-SS",
                                     "smc-ss-oracle": "SMC-SS (oracle)", "smc-yd": "SMC-YD",
                                     "smc-yd-oracle": "SMC-YD (oracle)"}

#: The four metrics of Tables 3-7, in the paper's column order.
PAPER_METRICS: tuple[str, ...] = (
    "mean_dis_cm", "rms_dis_cm", "mean_abs_e_theta_deg", "rms_e_theta_deg",
)


def _ordered(values: Iterable[object], known: Sequence[str]) -> list[str]:
    present = {str(v) for v in values}
    return [k for k in known if k in present] + sorted(present - set(known))


def ordered_manoeuvres(values: Iterable[object]) -> list[str]:
    """Distinct manoeuvres: the paper's (straight, circular, bow) first, others sorted."""
    return _ordered(values, MANOEUVRE_ORDER)


def ordered_controllers(values: Iterable[object]) -> list[str]:
    """Distinct controllers: smc, smc-ss, smc-yd (and their oracle runs) first, others
    sorted."""
    return _ordered(values, CONTROLLER_ORDER)


def manoeuvre_title(manoeuvre: str) -> str:
    return MANOEUVRE_TITLES.get(manoeuvre, manoeuvre)


def controller_title(controller: str) -> str:
    return CONTROLLER_TITLES.get(controller, controller.upper())


def to_float(value: Any) -> float:
    """A frame cell as a float (pandas types its scalars as a wide union)."""
    return float(value)


def improvement_pct(base: float, new: float) -> float:
    """Improvement of ``new`` over ``base``, (base - new) / base x 100 (lower is better)."""
    return (base - new) / base * 100.0 if base != 0 else math.nan


def improvement_column(metric: str) -> str:
    """``mean_dis_cm`` -> ``mean_dis_impr_pct`` (the unit of an improvement is %)."""
    stem, _, unit = metric.rpartition("_")
    return f"{stem or unit}_impr_pct"


# --- data -----------------------------------------------------------------------------------


def averages(per_run: pd.DataFrame, metrics: Sequence[str] = PAPER_METRICS) -> pd.DataFrame:
    """Mean over trials of each metric per (manoeuvre, controller), the Average rows of Tables
    3-5 and Tables 6-7. A metric with an empty value in any trial averages to NaN (an average
    of fewer trials than the table shows would mislead). Columns: manoeuvre, controller, runs,
    then ``metrics``; rows in paper order."""
    rows = []
    for manoeuvre in ordered_manoeuvres(per_run["manoeuvre"]):
        of_m = per_run[per_run["manoeuvre"] == manoeuvre]
        for controller in ordered_controllers(of_m["controller"]):
            group = of_m[of_m["controller"] == controller]
            means = {m: float(group[m].mean(skipna=False)) for m in metrics}
            rows.append({"manoeuvre": manoeuvre, "controller": controller,
                         "runs": len(group), **means})
    return pd.DataFrame(rows, columns=["manoeuvre", "controller", "runs", *metrics])


def improvements(
    avg: pd.DataFrame, baseline: str, metrics: Sequence[str] = PAPER_METRICS
) -> pd.DataFrame:
    """Improvement (%) of every other controller over ``baseline`` per manoeuvre (Table 7's
    percentages), computed from the full-precision averages. Manoeuvres without the baseline
    are left out. Columns: manoeuvre, baseline, controller, ``<metric stem>_impr_pct``."""
    columns = ["manoeuvre", "baseline", "controller", *(improvement_column(m) for m in metrics)]
    rows = []
    for manoeuvre in ordered_manoeuvres(avg["manoeuvre"]):
        of_m = avg[avg["manoeuvre"] == manoeuvre].set_index("controller")
        if baseline not in of_m.index:
            continue
        for controller in of_m.index:
            if controller == baseline:
                continue
            rows.append({
                "manoeuvre": manoeuvre, "baseline": baseline, "controller": controller,
                **{improvement_column(m): improvement_pct(to_float(of_m.at[baseline, m]),
                                                          to_float(of_m.at[controller, m]))
                   for m in metrics},
            })
    return pd.DataFrame(rows, columns=columns)


# --- layout ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Header:
    """A column heading in each output format."""

    csv: str
    md: str
    tex: str


METRIC_HEADERS: dict[str, Header] = {
    "mean_dis_cm": Header("M dis (cm)", "M *dis*", "M $dis$"),
    "rms_dis_cm": Header("RMS dis (cm)", "RMS *dis*", "RMS $dis$"),
    "mean_abs_e_theta_deg": Header("M |e_theta| (deg)", "M \\|eθ\\|", "M $|e_\\theta|$"),
    "rms_e_theta_deg": Header("RMS e_theta (deg)", "RMS eθ", "RMS $e_\\theta$"),
    "rms_e_x_cm": Header("RMS e_x (cm)", "RMS e<sub>x</sub>", "RMS $e_x$"),
    "rms_e_y_cm": Header("RMS e_y (cm)", "RMS e<sub>y</sub>", "RMS $e_y$"),
    "convergence_time_s": Header("t_c (s)", "t<sub>c</sub> (s)", "$t_c$ (s)"),
}


def metric_header(metric: str) -> Header:
    return METRIC_HEADERS.get(metric, Header(metric, metric, _tex_escape(metric)))


@dataclass(frozen=True)
class Table:
    """A table in a paper's layout: a stub column of row labels, value columns, optional
    group headings spanning value columns, and text cells."""

    name: str
    caption: str
    stub: Header
    columns: tuple[Header, ...]
    rows: tuple[tuple[str, tuple[str, ...]], ...]
    groups: tuple[tuple[str, int], ...] = ()


def _fmt(value: float, decimals: int, sign: bool = False) -> str:
    """Round half up on the shortest decimal form of ``value``, as by hand: the mean of 32.42
    and 31.91 is 32.165, shown 32.17 (the double just below it would print 32.16)."""
    if value is None or not math.isfinite(value):
        return "–"
    exact = Decimal(repr(float(value))).quantize(Decimal(1).scaleb(-decimals), ROUND_HALF_UP)
    return f"{exact:+.{decimals}f}" if sign else f"{exact:.{decimals}f}"


def _conditions(per_run: pd.DataFrame) -> str:
    terrains = sorted({t for t in per_run["terrain"].astype(str) if t})
    return f" on {', '.join(terrains)} terrain" if terrains else ""


_UNITS_NOTE = "M: mean of, dis in cm, and e_theta in degree."


def spread_over_trials(per_run: pd.DataFrame,
                       metrics: Sequence[str] = PAPER_METRICS) -> pd.DataFrame:
    """Sample standard deviation (ddof 1) over the trials of each metric per (manoeuvre,
    controller), the spread of :func:`averages`; NaN with fewer than two trials, or an empty
    value in any. Same columns and rows as :func:`averages`."""
    rows = []
    for manoeuvre in ordered_manoeuvres(per_run["manoeuvre"]):
        of_m = per_run[per_run["manoeuvre"] == manoeuvre]
        for controller in ordered_controllers(of_m["controller"]):
            group = of_m[of_m["controller"] == controller]
            sds = {m: float(group[m].std(ddof=1, skipna=False)) if len(group) > 1
                   else math.nan for m in metrics}
            rows.append({"manoeuvre": manoeuvre, "controller": controller,
                         "runs": len(group), **sds})
    return pd.DataFrame(rows, columns=["manoeuvre", "controller", "runs", *metrics])


def trials_table(
    per_run: pd.DataFrame, manoeuvre: str, metrics: Sequence[str] = PAPER_METRICS,
    decimals: int = 2, spread: bool = False,
) -> Table:
    """Tables 3-5: one row per trial and an Average row; each cell lists the controllers'
    values in order ("SMC, SMC-SS"). ``spread``: and an SD row after the Average (the sample
    standard deviation over the trials, :func:`spread_over_trials`), which the paper does
    not print."""
    of_m = per_run[per_run["manoeuvre"] == manoeuvre]
    if of_m.empty:
        raise DataError(f"no runs of manoeuvre {manoeuvre!r}")
    controllers = ordered_controllers(of_m["controller"])
    avg = averages(of_m, metrics).set_index("controller")
    values = {(str(c), int(t)): v for c, t, v in zip(
        of_m["controller"], of_m["trial"], of_m[list(metrics)].to_numpy(dtype=float), strict=True)}
    rows = []
    for trial in sorted({int(t) for t in of_m["trial"]}):
        cells = tuple(
            ", ".join(_fmt(float(values[(c, trial)][j]), decimals) if (c, trial) in values
                      else "–" for c in controllers)
            for j in range(len(metrics)))
        rows.append((str(trial), cells))
    rows.append(("Average", tuple(
        ", ".join(_fmt(to_float(avg.at[c, m]), decimals) for c in controllers) for m in metrics
    )))
    if spread:
        sd = spread_over_trials(of_m, metrics).set_index("controller")
        rows.append(("SD", tuple(
            ", ".join(_fmt(to_float(sd.at[c, m]), decimals) for c in controllers)
            for m in metrics)))
    names = ", ".join(controller_title(c) for c in controllers)
    return Table(
        name=f"trials_{manoeuvre}",
        caption=(f"Performance of {' and '.join(controller_title(c) for c in controllers)} "
                 f"controllers tracking the {manoeuvre_title(manoeuvre).lower()} trajectory"
                 f"{_conditions(of_m)}. {_UNITS_NOTE}"
                 + (" SD: sample standard deviation over the trials." if spread else "")),
        stub=Header("Trial", "Trial", "Trial"),
        columns=tuple(metric_header(m) for m in metrics),
        rows=tuple(rows),
        groups=((names, len(metrics)),),
    )


def averages_table(
    per_run: pd.DataFrame, controller: str, baseline: str | None = None,
    metrics: Sequence[str] = PAPER_METRICS, decimals: int = 2,
) -> Table:
    """Table 6 (the baseline's averages per manoeuvre) or Table 7 (another controller's, each
    with its improvement over ``baseline`` in %, "11.21, +27.91")."""
    avg = averages(per_run, metrics)
    mine = avg[avg["controller"] == controller].set_index("manoeuvre")
    if mine.empty:
        raise DataError(f"no runs of controller {controller!r}")
    with_impr = baseline is not None and baseline != controller
    impr = pd.DataFrame()
    if with_impr and baseline is not None:  # this controller's rows (there may be others)
        impr = improvements(avg, baseline, metrics)
        impr = impr[impr["controller"] == controller].set_index("manoeuvre")
    rows = []
    for manoeuvre in mine.index:
        cells = []
        for m in metrics:
            cell = _fmt(to_float(mine.at[manoeuvre, m]), decimals)
            if with_impr:
                pct = (to_float(impr.at[manoeuvre, improvement_column(m)])
                       if manoeuvre in impr.index else math.nan)
                cell += ", " + _fmt(pct, decimals, sign=True)
            cells.append(cell)
        rows.append((manoeuvre_title(manoeuvre), tuple(cells)))
    headers = tuple(metric_header(m) for m in metrics)
    caption = (f"The average performance of the {controller_title(controller)} controller "
               f"tracking the desired trajectories{_conditions(per_run)}. {_UNITS_NOTE}")
    if with_impr and baseline is not None:
        headers = tuple(Header(h.csv + ", (%)", h.md + ", (%)", h.tex + ", (\\%)")
                        for h in headers)
        caption += (f" (%) indicates percentage improvement in comparison with the "
                    f"{controller_title(baseline)} controller.")
    return Table(
        name=f"averages_{controller}",
        caption=caption,
        stub=Header("Manoeuvre", "Manoeuvre", "Manoeuvre"),
        columns=headers,
        rows=tuple(rows),
        groups=((controller_title(controller), len(metrics)),),
    )


#: Tables 9-10: (metric column, header) per quantity; MAE of slip in percentage points.
ESTIMATOR_TABLE_COLUMNS: dict[str, tuple[tuple[str, Header], ...]] = {
    "slip": (
        ("slip_mae_pct", Header("MAE (%) (lower better)", "MAE (↓)", "MAE ($\\downarrow$)")),
        ("slip_smape_pct", Header("SMAPE (%) (lower better)", "SMAPE (↓)",
                                  "SMAPE ($\\downarrow$)")),
        ("slip_f1_pct", Header("F1 (%) (higher better)", "F1 (↑)", "F1 ($\\uparrow$)")),
    ),
    "skid": (
        ("skid_mae_mmps", Header("MAE (mm/s) (lower better)", "MAE (↓)",
                                 "MAE ($\\downarrow$)")),
        ("skid_smape_pct", Header("SMAPE (%) (lower better)", "SMAPE (↓)",
                                  "SMAPE ($\\downarrow$)")),
        ("skid_acc_pct", Header("Acc (%) (higher better)", "Acc (↑)", "Acc ($\\uparrow$)")),
    ),
}


def estimator_table(
    summary: pd.DataFrame, quantity: str, labels: Mapping[str, str] | None = None,
    decimals: int = 2,
) -> Table:
    """Table 9 (``quantity="slip"``) or 10 (``"skid"``) from evaluate's pooled estimator
    summary (its ``all`` rows); ``labels`` renames estimator kinds (``learned: CNN-LSTM``)."""
    if quantity not in ESTIMATOR_TABLE_COLUMNS:
        raise ValueError(f"quantity must be one of {', '.join(ESTIMATOR_TABLE_COLUMNS)}")
    spec = ESTIMATOR_TABLE_COLUMNS[quantity]
    pooled = summary[(summary["manoeuvre"] == "all") & (summary[f"{quantity}_n"] > 0)]
    if pooled.empty:
        raise DataError(f"no run logged both the actual and the estimated {quantity}")
    labels = labels or {}
    rows = tuple(
        (labels.get(str(r["estimator"]), str(r["estimator"])),
         tuple(_fmt(to_float(r[col]), decimals) for col, _ in spec))
        for _, r in pooled.iterrows()
    )
    what = "slip" if quantity == "slip" else "undesired skid"
    return Table(
        name=f"estimator_{quantity}",
        caption=(f"Regression and classification results of the {what} estimator over "
                 f"{int(pooled['runs'].sum())} runs (↑, ↓: highest and lowest number "
                 "desirable, respectively)."),
        stub=Header("Model", "Model", "Model"),
        columns=tuple(h for _, h in spec),
        rows=rows,
        groups=(("Regression", 2), ("Classification", 1)),
    )


def paper_tables(
    per_run: pd.DataFrame, estimators: pd.DataFrame | None = None,
    baseline: str | None = "smc", decimals: int = 2,
    estimator_labels: Mapping[str, str] | None = None, spread: bool = False,
) -> list[Table]:
    """Every table the data support: Tables 3-5 per manoeuvre (if any of their metrics has a
    value; ``spread``: with the SD row over the trials), Tables 6-7 per controller
    (improvements over ``baseline`` if it has runs), and Tables 9-10 from evaluate's pooled
    ``estimators`` summary (if estimates were logged)."""
    controllers = ordered_controllers(per_run["controller"])
    base = baseline if baseline in controllers else None
    tables = []
    for manoeuvre in ordered_manoeuvres(per_run["manoeuvre"]):
        of_m = per_run.loc[per_run["manoeuvre"] == manoeuvre, list(PAPER_METRICS)]
        if of_m.notna().to_numpy().any():
            tables.append(trials_table(per_run, manoeuvre, decimals=decimals, spread=spread))
    tables += [averages_table(per_run, c, base, decimals=decimals) for c in controllers]
    if estimators is not None:
        for quantity in ESTIMATOR_TABLE_COLUMNS:
            if (estimators[f"{quantity}_n"] > 0).any():
                tables.append(estimator_table(estimators, quantity, estimator_labels, decimals))
    return tables


# --- rendering ------------------------------------------------------------------------------


def table_frame(table: Table) -> pd.DataFrame:
    """The table as a frame for CSV: flat headings, each prefixed by its group heading."""
    names = []
    i = 0
    for label, span in table.groups or (("", len(table.columns)),):
        for header in table.columns[i:i + span]:
            names.append(f"{label}: {header.csv}" if label else header.csv)
        i += span
    return pd.DataFrame([cells for _, cells in table.rows], columns=names,
                        index=pd.Index([label for label, _ in table.rows], name=table.stub.csv))


def _md_cell(text: str) -> str:
    return text.replace("|", "\\|")


def to_markdown(table: Table) -> str:
    """GitHub Markdown; group headings in the header row, column headings in bold below."""
    n = len(table.columns)
    lines = [f"{table.caption}", ""]
    if table.groups:
        top = [table.stub.md]
        for label, span in table.groups:
            top += [_md_cell(label)] + [""] * (span - 1)
        lines.append("| " + " | ".join(top) + " |")
        lines.append("|" + "---|" * (n + 1))
        lines.append("| | " + " | ".join(f"**{h.md}**" for h in table.columns) + " |")
    else:
        lines.append("| " + " | ".join([table.stub.md, *(h.md for h in table.columns)]) + " |")
        lines.append("|" + "---|" * (n + 1))
    for label, cells in table.rows:
        lines.append("| " + " | ".join([f"**{_md_cell(label)}**", *map(_md_cell, cells)]) + " |")
    return "\n".join(lines) + "\n"


_TEX_SPECIAL = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#",
                "_": r"\_", "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}",
                "^": r"\textasciicircum{}", "–": "--", "−": "-", "↑": r"$\uparrow$",
                "↓": r"$\downarrow$", "θ": r"$\theta$", "σ": r"$\sigma$"}


def _tex_escape(text: str) -> str:
    return "".join(_TEX_SPECIAL.get(ch, ch) for ch in text)


def to_latex(table: Table) -> str:
    """A LaTeX ``table`` (needs ``booktabs``); a rule above the Average row if there is one."""
    n = len(table.columns)
    out = [r"\begin{table}[t]", r"\centering",
           r"\caption{" + _tex_escape(table.caption) + "}",
           r"\label{tab:" + table.name + "}",
           r"\begin{tabular}{l" + "c" * n + "}", r"\toprule"]
    if table.groups:
        spans = []
        rules = []
        col = 2
        for label, span in table.groups:
            spans.append(rf"\multicolumn{{{span}}}{{c}}{{{_tex_escape(label)}}}")
            rules.append(rf"\cmidrule(lr){{{col}-{col + span - 1}}}")
            col += span
        out.append(" & " + " & ".join(spans) + r" \\")
        out.append(" ".join(rules))
    out.append(" & ".join([table.stub.tex, *(h.tex for h in table.columns)]) + r" \\")
    out.append(r"\midrule")
    for label, cells in table.rows:
        if label == "Average":
            out.append(r"\midrule")
        out.append(" & ".join(_tex_escape(x) for x in (label, *cells)) + r" \\")
    out += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(out) + "\n"


def write_table(table: Table, folder: Path,
                formats: Sequence[str] = ("csv", "md", "tex")) -> list[Path]:
    """Write ``<name>.<format>`` into ``folder`` for each of csv, md, tex; returns the paths."""
    paths = []
    for fmt in formats:
        path = folder / f"{table.name}.{fmt}"
        if fmt == "csv":
            with atomic_path(path) as tmp:
                table_frame(table).to_csv(tmp)
        elif fmt in ("md", "tex"):
            write_text(path, to_markdown(table) if fmt == "md" else to_latex(table))
        else:
            raise ValueError(f"unknown table format {fmt!r}: use csv, md or tex")
        paths.append(path)
    return paths


# --- comparison with printed values ----------------------------------------------------------

PRINTED_COLUMNS: tuple[str, ...] = (
    "table", "manoeuvre", "controller", "metric", "quantity", "printed",
)


def _decimals(text: str) -> int:
    try:
        exponent = Decimal(text.strip()).as_tuple().exponent
    except InvalidOperation:
        raise ValueError(f"not a number: {text!r}") from None
    return max(0, -int(exponent)) if isinstance(exponent, int) else 0


def read_printed(path: Path | str) -> pd.DataFrame:
    """Values printed in a paper, one cell a row (:data:`PRINTED_COLUMNS`); ``quantity`` is
    ``average`` or ``improvement_pct``; ``printed`` is kept as text, so its decimals count."""
    path = Path(path)
    if not path.is_file():
        raise DataError(f"{path}: printed-values CSV not found")
    frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    missing = [c for c in PRINTED_COLUMNS if c not in frame]
    if missing:
        raise DataError(f"{path}: missing columns: {', '.join(missing)}")
    for i, row in frame.iterrows():
        line = int(str(i)) + 2
        if row["quantity"] not in ("average", "improvement_pct"):
            raise DataError(f"{path}: line {line}: quantity must be average or improvement_pct, "
                            f"got {row['quantity']!r}")
        try:
            _decimals(row["printed"])
        except ValueError as exc:
            raise DataError(f"{path}: line {line}: printed: {exc}") from None
    return frame[list(PRINTED_COLUMNS)]


def _improvement_range(base: float, new: float, half: float) -> tuple[float, float]:
    """Range of (b - n)/b x 100 over b in base +- half, n in new +- half (monotone in each)."""
    if base - half <= 0 <= base + half:
        return -math.inf, math.inf
    corners = [improvement_pct(b, n) for b in (base - half, base + half)
               for n in (new - half, new + half)]
    return min(corners), max(corners)


def compare_printed(
    per_run: pd.DataFrame, printed: pd.DataFrame, baseline: str, average_decimals: int = 2,
) -> pd.DataFrame:
    """Check printed table cells against the per-run values, taken as exact.

    An ``average`` cell is consistent if the mean of the trials rounds to it (within half a
    unit of its last printed digit). An ``improvement_pct`` cell of controller C is consistent
    if some baseline and C averages within rounding to ``average_decimals`` of the trials'
    means (papers compute percentages from their printed averages) give a percentage that
    rounds to it. Returns the printed rows with ``computed`` (full precision), the range
    ``low``..``high`` the printed value may come from, and ``consistent``.
    """
    metrics = sorted(set(printed["metric"]))
    unknown = [m for m in metrics if m not in per_run]
    if unknown:
        raise DataError(f"printed values name unknown metrics: {', '.join(unknown)}")
    avg = averages(per_run, metrics).set_index(["manoeuvre", "controller"])
    half_avg = 0.5 * 10.0 ** -average_decimals
    out = []
    for _, row in printed.iterrows():
        m, c, metric = row["manoeuvre"], row["controller"], row["metric"]
        p = to_float(row["printed"])
        half_p = 0.5 * 10.0 ** -_decimals(row["printed"])
        computed = low = high = math.nan
        if row["quantity"] == "average":
            if (m, c) in avg.index:
                computed = low = high = to_float(avg.at[(m, c), metric])
        elif (m, c) in avg.index and (m, baseline) in avg.index:
            b, n = to_float(avg.at[(m, baseline), metric]), to_float(avg.at[(m, c), metric])
            computed = improvement_pct(b, n)
            low, high = _improvement_range(b, n, half_avg)
        eps = 1e-9 * max(1.0, abs(p))
        consistent = bool(low - eps <= p + half_p and p - half_p <= high + eps)
        out.append({**row.to_dict(), "computed": computed, "low": low, "high": high,
                    "consistent": consistent})
    return pd.DataFrame(out, columns=[*PRINTED_COLUMNS, "computed", "low", "high", "consistent"])
