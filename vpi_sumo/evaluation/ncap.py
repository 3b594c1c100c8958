"""The protocol-style result table of the Euro NCAP-style cases (``vpi-sumo ncap``; docs/ncap.md).

One row per case × test speed × method, read from a results folder's ``episodes.csv`` (the case is the
scenario's ``dataset``, the test speed its ``ego_speed_kmh``): whether contact was avoided, the impact speed and
the speed reduction. The verdicts we apply, stated here and in every output:

- a test **passes** when contact is avoided (no overlap of the ego's footprint with the pedestrian, and no
  collision reported by SUMO); otherwise it fails, with its impact speed and speed reduction reported;
- the **control** method (``no_brake``, nothing of ours brakes) must make contact in every test, or the case is
  not a real conflict; a control that avoids contact is reported as an invalid test, not as a pass.

These are our criteria, not Euro NCAP's scoring (which awards points by impact-speed bands per vehicle); the
table gives what that scoring needs.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import pandas as pd

CONTROL_METHOD = "no_brake"
NCAP_COLUMNS: tuple[str, ...] = ("case", "speed_kmh", "method", "avoided", "impact_speed_kmh",
                                 "speed_reduction_kmh", "verdict", "error")
PASS_CRITERION = "pass = contact avoided; the control method (no_brake) must make contact in every test"


def ncap_table(episodes: pd.DataFrame) -> pd.DataFrame:
    """The per-test rows (``NCAP_COLUMNS``), ordered by case (as first met), speed and method."""
    rows = []
    cases = list(dict.fromkeys(episodes["dataset"]))
    methods = list(dict.fromkeys(episodes["method"]))
    for r in episodes.itertuples(index=False):
        error = str(getattr(r, "error", "") or "")
        if error and error != "nan":
            verdict, avoided, impact, reduction = "error", None, math.nan, math.nan
        else:
            avoided = int(r.collision) == 0
            impact = float(r.impact_speed_kmh) if not avoided else 0.0
            reduction = float(r.ego_speed_kmh) - impact
            error = ""
            if r.method == CONTROL_METHOD:
                verdict = "control ok" if not avoided else "invalid test"
            else:
                verdict = "pass" if avoided else "fail"
        rows.append({"case": r.dataset, "speed_kmh": float(r.ego_speed_kmh), "method": r.method,
                     "avoided": avoided, "impact_speed_kmh": impact, "speed_reduction_kmh": reduction,
                     "verdict": verdict, "error": error})
    table = pd.DataFrame(rows, columns=list(NCAP_COLUMNS))
    table["_c"] = table["case"].map({c: i for i, c in enumerate(cases)})
    table["_m"] = table["method"].map({m: i for i, m in enumerate(methods)})
    return table.sort_values(["_c", "speed_kmh", "_m"]).drop(columns=["_c", "_m"]).reset_index(drop=True)


def ncap_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per case × method: tests, passed (for the control: tests that made contact), the highest test speed up to
    which every test from the lowest passed (nan for the control), and the mean impact speed of the contacts."""
    out = []
    for (case, method), part in table.groupby(["case", "method"], sort=False):
        part = part.sort_values("speed_kmh")
        control = method == CONTROL_METHOD
        ok = part["verdict"] == ("control ok" if control else "pass")
        clean_up_to = math.nan if control else 0.0
        if not control:
            for speed, good in zip(part["speed_kmh"], ok, strict=True):
                if not good:
                    break
                clean_up_to = speed
        contacts = part[part["avoided"] == False]  # noqa: E712  (None = error rows stay out)
        out.append({"case": case, "method": method, "tests": len(part), "passed": int(ok.sum()),
                    "avoided_up_to_kmh": clean_up_to,
                    "mean_impact_speed_kmh": float(contacts["impact_speed_kmh"].mean()) if len(contacts) else 0.0})
    return pd.DataFrame(out)


def control_valid(table: pd.DataFrame) -> tuple[int, int]:
    """(tests where the control made contact, control tests)."""
    control = table[table["method"] == CONTROL_METHOD]
    return int((control["verdict"] == "control ok").sum()), len(control)


def ncap_markdown(table: pd.DataFrame, summary: pd.DataFrame) -> str:
    ok, n = control_valid(table)
    lines = ["# Euro NCAP-style car-to-pedestrian results", "",
             f"Verdicts: {PASS_CRITERION}. Control: {ok} of {n} control tests made contact"
             + (" (every case is a real conflict)." if ok == n and n else "; the others are invalid tests."), "",
             "## Summary", "",
             "Passed: tests with contact avoided (for the control: tests with contact). Avoided up to: the "
             "highest test speed up to which every test from the lowest passed (0 = the lowest failed).", "",
             "| case | method | passed | avoided up to km/h | mean impact speed of contacts km/h |",
             "|---|---|---|---|---|"]
    for r in summary.itertuples():
        control = r.method == CONTROL_METHOD
        passed = f"{r.passed} / {r.tests}" + (" contact (control)" if control else "")
        up_to = "–" if control else f"{r.avoided_up_to_kmh:g}"
        lines.append(f"| {r.case} | {r.method} | {passed} | {up_to} | {r.mean_impact_speed_kmh:.1f} |")
    methods = list(dict.fromkeys(table["method"]))
    lines += ["", "## Impact speed (km/h; 0 = avoided) per case and test speed", ""]
    for case, part in table.groupby("case", sort=False):
        lines += [f"### {case}", "", "| km/h | " + " | ".join(methods) + " |",
                  "|---|" + "---|" * len(methods)]
        for speed, row in part.groupby("speed_kmh", sort=True):
            cells = []
            for m in methods:
                r = row[row["method"] == m]
                if not len(r):
                    cells.append("–")
                elif r["verdict"].iloc[0] == "error":
                    cells.append("error")
                else:
                    cells.append(f"{r['impact_speed_kmh'].iloc[0]:.1f}")
            lines.append(f"| {speed:g} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def junit_xml(table: pd.DataFrame, name: str = "ncap") -> ET.ElementTree:
    """One test suite per method, one test case per case × speed; a failed test carries its impact speed."""
    root = ET.Element("testsuites", name=name)
    for method, part in table.groupby("method", sort=False):
        failures = int((part["verdict"].isin(["fail", "invalid test"])).sum())
        errors = int((part["verdict"] == "error").sum())
        suite = ET.SubElement(root, "testsuite", name=str(method), tests=str(len(part)), failures=str(failures),
                              errors=str(errors))
        for r in part.itertuples():
            case = ET.SubElement(suite, "testcase", classname=f"{name}.{method}", name=f"{r.case}@{r.speed_kmh:g}")
            if r.verdict in ("fail", "invalid test"):
                what = (f"contact at {r.impact_speed_kmh:.1f} km/h "
                        f"(speed reduction {r.speed_reduction_kmh:.1f} km/h)"
                        if r.verdict == "fail" else "the control avoided contact: not a real conflict")
                ET.SubElement(case, "failure", message=what, type=r.verdict)
            elif r.verdict == "error":
                ET.SubElement(case, "error", message=r.error[:500])
    ET.indent(root)
    return ET.ElementTree(root)


def write_ncap(out: Path, episodes: pd.DataFrame) -> dict[str, Path]:
    """``ncap_results.csv``, ``ncap_summary.csv``, ``ncap.md`` and ``ncap_junit.xml`` in ``out`` (each written
    whole, then moved into place)."""
    table = ncap_table(episodes)
    summary = ncap_summary(table)
    paths = {"results": out / "ncap_results.csv", "summary": out / "ncap_summary.csv", "markdown": out / "ncap.md",
             "junit": out / "ncap_junit.xml"}
    for key, frame in (("results", table), ("summary", summary)):
        tmp = paths[key].with_suffix(".tmp")
        frame.round(3).to_csv(tmp, index=False)
        tmp.replace(paths[key])
    tmp = paths["markdown"].with_suffix(".tmp")
    tmp.write_text(ncap_markdown(table, summary))
    tmp.replace(paths["markdown"])
    tmp = paths["junit"].with_suffix(".tmp")
    junit_xml(table).write(tmp, encoding="utf-8", xml_declaration=True)
    tmp.replace(paths["junit"])
    return paths
