"""Write ``docs/results.md`` from the result files alone: no number on that page is typed by hand.

Every table names the file it reads and the command that wrote that file; a result not yet run
says so. ``tests/repo/test_report.py`` regenerates the page and fails if it differs from the
committed one, so the page cannot drift from its files.

    python benchmarks/report.py [--check]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"
PAGE = ROOT / "docs" / "results.md"
SPEED = (
    "python benchmarks/speed.py --episodes 5 --throughput --versus 41a9d47 "
    "--out benchmarks/results/speed/speed.json"
)


def _load(path: Path):
    if not path.is_file():
        return None
    if path.suffix == ".json":
        return json.loads(path.read_text())
    return pd.read_csv(path, comment="#")


def _source(path: Path, command: str) -> str:
    return f"*File: `{path.relative_to(ROOT)}`, written by `{command}`.*\n"


def _cm(value) -> str:
    return "-" if value is None else f"{100 * float(value):.2f}"


def _per_task(values: dict, fmt=lambda v: f"{v:.2f}") -> str:
    """``left_hand 4.21, right_hand -`` from a per-task dict (None shown as -)."""
    return ", ".join(f"{n} {'-' if v is None else fmt(v)}" for n, v in values.items())


def _needed(errors: dict, needed) -> str:
    """The errors [cm] of the goals a scenario's success needs, as :func:`_per_task`."""
    return _per_task({n: errors[n] for n in needed}, _cm)


def _missing(path: Path, command: str) -> str:
    return f"Not run yet: `{command}` writes `{path.relative_to(ROOT)}`.\n"


def scenarios() -> str:
    import mtof_gym
    from mtof_gym.scenarios.witness import load_witness, status

    path = RESULTS / "difficulty" / "difficulty.json"
    diff = _load(path) or {}
    lines = [
        "| id | robot | tasks | status | sigma | random successes (95 % CI) | tier |",
        "|---|---|---|---|---|---|---|",
    ]
    for env_id in mtof_gym.CURRENT_IDS:
        sc = mtof_gym.load_scenario(env_id)
        # v2 and v3 keep v1's rule, sigma and instance 1: the newest measured version's
        # difficulty carries over (CHANGELOG.md)
        name, _, version = env_id.rpartition("-v")
        older = [f"{name}-v{k}" for k in range(int(version), -1, -1)]
        d = next((diff[i] for i in older if i in diff), None)
        rate = "-"
        if d:
            lo, hi = d["ci95"]
            rate = f"{d['successes']}/{d['n']} ({100 * lo:.1f}-{100 * hi:.1f} %)"
        lines.append(
            f"| `{env_id}` | {sc.robot} | {', '.join(t.name for t in sc.optimised_tasks)} | "
            f"{status(env_id)} | {sc.recommended_sigma:g} | {rate} | "
            f"{d['tier'] if d else '-'} |"
        )
    witnessed = [i for i in mtof_gym.SCENARIO_IDS if load_witness(i) is not None]
    text = "\n".join(lines) + "\n\n" + _source(path, "python benchmarks/difficulty.py")
    text += (
        "*A v2 id's random successes are its v1's: v2 changes only the cost, which random "
        'actions do not see (CHANGELOG.md, "Environments").*\n\n'
    )
    text += (
        "*Status from `envs/witnesses/` (written by `python benchmarks/witnesses.py`): "
        f"{len(witnessed)} of {len(mtof_gym.SCENARIO_IDS)} ids have a witness.*\n"
    )
    return text


def witnesses() -> str:
    import mtof_gym
    from mtof_gym.scenarios.witness import load_witness

    lines = [
        "| id | how it was found | needed goals' errors where the rule looks [cm] "
        "| CoP margin [cm] |",
        "|---|---|---|---|",
    ]
    for env_id in mtof_gym.SCENARIO_IDS:
        w = load_witness(env_id)
        needed = mtof_gym.load_scenario(env_id).success_goals
        if w is None:
            closest = RESULTS / "witness_search" / f"{env_id}.json"
            if not closest.is_file():
                lines.append(f"| `{env_id}` | open: no witness known | - | - |")
                continue
            c = json.loads(closest.read_text())
            r = c["record"]
            if "searches" in c:
                spent = f"{c['rollouts_in_all']} rollouts over {len(c['searches'])} searches"
            else:
                spent = f"the last search ({c['found_by']['rollouts']} rollouts)"
            lines.append(
                f"| `{env_id}` | open: none in {spent}; its closest action | "
                f"{_needed(r['rule_errors'], needed)} | {_cm(r['support_margin'])} |"
            )
            continue
        r = w["record"]
        how = w["found_by"]["how"]
        if how == "search":
            f = w["found_by"]
            how = f"search ({f['stage']} stage), {f['rollouts']} rollouts, seed {f['seed']}"
            start = ROOT / f["start_from"] if f.get("start_from") else None
            if start is not None and start.is_file():
                before = json.loads(start.read_text())
                if "searches" in before:
                    how += (
                        f", from the closest action of {before['rollouts_in_all']} earlier "
                        f"rollouts over {len(before['searches'])} searches"
                    )
        errors = _needed(r["rule_errors"], needed)
        lines.append(f"| `{env_id}` | {how} | {errors} | {_cm(r['support_margin'])} |")
    return (
        "\n".join(lines)
        + "\n\n*Files: `envs/witnesses/<id>.json`; for an open id, the closest action of its last "
        "search in `benchmarks/results/witness_search/<id>.json` (a longer search starts from it: "
        "`python benchmarks/witnesses.py --ids ID --stages cmaes --start-from FILE`).*\n"
    )


PROBES = ROOT / "benchmarks" / "probes" / "results"
END_EQ = (
    "python benchmarks/probes/end_equilibrium.py "
    "--out benchmarks/probes/results/end_equilibrium.json"
)


def open_ids() -> str:
    """What the open ids' episodes end in: each needed task alone at action 0, and its final
    error over action 0, the kept closest action and seeded random actions (complete episodes)."""
    from mtof_gym.scenarios.witness import load_witness

    path = PROBES / "end_equilibrium.json"
    data = _load(path)
    if data is None:
        return _missing(path, END_EQ)
    lines = [
        "Every DMP ends on its goal, so the hold that the settled rule judges is the controller's "
        "equilibrium with the references on their goals; an action changes it only through the "
        "posture the motion ends in. Errors [cm] of each needed task: alone at action 0 (final); "
        "with all tasks, over action 0, the kept closest action and seeded random actions "
        "(complete episodes), final and where the rule looks (a deactivated task: at its "
        "deactivation):\n",
        "| id | task | alone, action 0 | all: final, least | all: final, most "
        "| all: rule's, least | complete episodes |",
        "|---|---|---|---|---|---|---|",
    ]
    for env_id, res in data["ids"].items():
        for name, t in res["tasks"].items():
            lines.append(
                f"| `{env_id}` | {name} | {_cm(t['alone_action_0'])} | {_cm(t['final_min'])} | "
                f"{_cm(t['final_max'])} | {_cm(t['rule_min'])} | {res['complete_episodes']} |"
            )
    text = "\n".join(lines) + "\n\n" + _source(path, END_EQ)
    since = [i for i in data["ids"] if load_witness(i) is not None]
    if since:
        text += (
            "\nProbed while open, with a witness since (graded now): "
            + ", ".join(f"`{i}`" for i in since)
            + ". The rows show what the episodes ended in before a witness search found "
            "another equilibrium.\n"
        )
    path = PROBES / "joint_reach_open_ids.json"
    hold = _load(path)
    command = (
        "cd benchmarks/probes && python joint_reach.py --ids MTOF-G1-Configuration-v1 "
        "MTOF-G1-HeadAndPalms-v1 MTOF-HeadAndPalms-v1 --out results/joint_reach_open_ids.json"
    )
    if hold is None:
        return text + "\n" + _missing(path, command)
    text += (
        "\nCan the controller hold every goal at once? A whole-body IK puts the palms (and the "
        f"head) on their goals ({hold['starts']} starts), the simulator starts at rest in its "
        f"posture with the references on the goals, and after {hold['hold']:g} s every goal must "
        "be within 2 cm (*holdable*). Errors [cm]: the IK's largest, then per goal after the hold "
        "(left palm, right palm, then the head):\n\n"
        "| id | pelvis | IK, largest | after the hold | end | holdable |\n"
        "|---|---|---|---|---|---|\n"
    )
    for pair in hold["pairs"]:
        for label, name in (("pelvis_free", "free"), ("pelvis_held", "held")):
            r = pair[label]
            after = ", ".join(_cm(e) for e in r["hold_final_errors"])
            text += (
                f"| `{pair['source']}` | {name} | {_cm(max(r['ik_errors']))} | {after} | "
                f"{r['hold_termination'] or 'complete'} | {r['holdable']} |\n"
            )
    return text + "\n" + _source(path, command)


def rates() -> str:
    path = RESULTS / "rates" / "rates.json"
    data = _load(path)
    if data is None:
        return _missing(path, "python benchmarks/rates.py")
    lines = ["| QP period [ms] | physics step [ms] | admissible | violations of the rule |"]
    lines.append("|---|---|---|---|")
    for c in sorted(data["candidates"], key=lambda c: (c["control_period_s"], c["physics_dt_s"])):
        rules = sorted({v.split(":")[0] for v in c["violations"]})
        lines.append(
            f"| {1e3 * c['control_period_s']:g} | {1e3 * c['physics_dt_s']:g} | "
            f"{'yes' if c['admissible'] else 'no'} | {len(c['violations'])} "
            f"({', '.join(rules) or 'none'}) |"
        )
    chosen = data["chosen"]
    text = "\n".join(lines) + "\n\n"
    text += (
        f"Shipped: QP every {1e3 * chosen['control_period_s']:g} ms on "
        f"{1e3 * chosen['physics_dt_s']:g} ms physics steps ({data['probes_per_candidate']} "
        "probes per candidate; the rule is in the file).\n\n"
    )
    return text + _source(path, "python benchmarks/rates.py")


def alignment_design() -> str:
    path = RESULTS / "alignment" / "design.json"
    command = "python benchmarks/alignment.py --design --choose"
    data = _load(path)
    if data is None:
        return _missing(path, command)
    w = data["chosen_w"]
    lines = [
        f"The weight rule (in the file) chose w = {w:g} for `rule` "
        f"({'every scenario reaches' if data['reached_target'] else 'not every scenario reaches'}"
        " an AUC of 0.95 on the design set). On the design set (instances 2 and 3, random actions "
        "and a CMA-ES run on the v1 cost), v1 cost against v1 cost + w * `rule`:",
        "",
        "| scenario | episodes | successes | AUC, v1 | AUC, chosen w | successes among the "
        "cheapest 5 %, v1 -> chosen w | overall |",
        "|---|---|---|---|---|---|---|",
    ]
    v1 = data["v1"]
    for scenario, v in data["table"][str(w)].items():
        lines.append(
            f"| `{scenario}` | {v['episodes']} | {v['successes']} | "
            f"{v1[scenario]['auc']:.3f} | {v['auc']:.3f} | "
            f"{100 * v1[scenario]['cheapest_5pct_success_share']:.0f} % -> "
            f"{100 * v['cheapest_5pct_success_share']:.0f} % | {100 * v['success_share']:.1f} % |"
        )
    return "\n".join(lines) + "\n\n" + _source(path, command)


def alignment_heldout() -> str:
    path = RESULTS / "alignment" / "alignment.json"
    command = "python benchmarks/alignment.py --heldout --judge"
    data = _load(path)
    if data is None:
        return _missing(path, command)
    lines = [
        "THE HELD-OUT MEASUREMENT (in `benchmarks/alignment.py`, committed before it ran): on "
        "instance 1 of every graded v2 scenario, the difficulty sample's 500 random actions and "
        "every rollout of 3 CMA-ES and 3 PI^BB runs on the v2 cost (100 rollouts each). A "
        "scenario passes with an AUC >= 0.9 and, in >= 90 % of the runs that found a success, a "
        "success as the run's lowest-cost rollout.",
        "",
        "| scenario | episodes | successes (random) | AUC [95 %] | successes among the cheapest "
        "5 % | overall | runs with a success: lowest-cost rollout a success | verdict |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for scenario, v in data["scenarios"].items():
        lo, hi = v["auc_95"]
        lowest = (
            "no run found one"
            if v["runs_with_a_success"] == 0
            else f"{round(v['lowest_is_success_share'] * v['runs_with_a_success'])} of "
            f"{v['runs_with_a_success']}"
        )
        auc = "-" if v["auc"] != v["auc"] else f"{v['auc']:.3f} [{lo:.3f}, {hi:.3f}]"
        lines.append(
            f"| `{scenario}` | {v['episodes']} | {v['successes']} ({v['random_successes']}) | "
            f"{auc} | {100 * v['cheapest_5pct_success_share']:.0f} % | "
            f"{100 * v['success_share']:.1f} % | {lowest} | "
            f"{'passes' if v['passes'] else 'fails'} |"
        )
    failed = [f"`{i}`" for i, v in data["scenarios"].items() if not v["passes"]]
    few = [f"`{i}` ({v['successes']})" for i, v in data["scenarios"].items() if v["successes"] < 5]
    notes = [
        "",
        "A scenario that fails leaves the graded set: its status is *misaligned* (`mtof list`; "
        "`envs/verdicts.json`), runnable but not graded"
        + (f"; here {', '.join(failed)}." if failed else "; none failed."),
    ]
    if few:
        notes.append(
            "Fewer than 5 successes in the held-out set, so the AUC rests on them alone: "
            + ", ".join(few)
            + "."
        )
    return "\n".join(lines + notes) + "\n\n" + _source(path, command)


def targets() -> str:
    path = RESULTS / "targets" / "targets.json"
    command = "python benchmarks/targets.py"
    data = _load(path)
    if data is None:
        return _missing(path, command)
    lines = [
        "THE LADDERS (in `benchmarks/targets.py`, committed before any suite run on v2): per "
        "graded v2 scenario, 30 cost targets log-spaced from action 0's cost to half the lowest "
        "marked target, with two marked: success (the witness's v2 cost) and compatibility (the "
        "paper's auto threshold, the tasks alone x 1.1).",
        "",
        "| scenario | targets | action 0 | success target | compatibility target | a known "
        "action meets the compatibility target |",
        "|---|---|---|---|---|---|",
    ]
    for scenario, m in data["scenarios"].items():
        lines.append(
            f"| `{scenario}` | {len(m['targets'])} | {m['f0']:.4g} | {m['f_success']:.4g} | "
            f"{m['f_compat']:.4g} | "
            f"{'yes' if m['compat_met_by_witness'] else 'no (the witness costs more)'} |"
        )
    return "\n".join(lines) + "\n\n" + _source(path, command)


def defaults() -> str:
    path = RESULTS / "defaults" / "defaults.json"
    command = "python benchmarks/defaults.py --run --choose"
    data = _load(path)
    if data is None:
        return _missing(path, command)
    runs = _load(RESULTS / "defaults" / "runs.json") or []
    lines = [
        "THE DEFAULTS RULE (in `benchmarks/defaults.py`, committed before the study ran): PI^BB "
        "(popsize 8) against CMA-ES on instances 4 and 5 of the three iCub graded v2 scenarios, "
        "300 rollouts, stop at success; the lower pooled ERT wins, PI^BB on a tie.",
        "",
        f"Chosen: `{data['candidate']}`, default budget {data['budget']} rollouts "
        + (
            "(90 % of its study runs succeed within it). "
            if data["reached_90pct"]
            else "(fewer than 90 % of its study runs succeed within any budget up to 300). "
        )
        + "ERT: "
        + ", ".join(f"{k} {v:.0f}" for k, v in data["ert"].items())
        + " rollouts.",
        "",
        "| scenario | instance | candidate | success | rollouts to success (of run) | wall [s] |",
        "|---|---|---|---|---|---|",
    ]
    for r in runs:
        n = r["first_success"] if r["success"] else "-"
        lines.append(
            f"| `{r['scenario']}` | {r['instance']} | {r['candidate']} | "
            f"{'yes' if r['success'] else 'no'} | {n} ({r['rollouts']}) | {r['wall_s']:.0f} |"
        )
    return "\n".join(lines) + "\n\n" + _source(path, command)


def qp_settings() -> str:
    path = RESULTS / "qp_settings" / "verdicts.json"
    command = "python benchmarks/rates.py --qp-settings"
    data = _load(path)
    if data is None:
        return _missing(path, command)
    lines = [
        "| candidate | controller options | admissible | violations of the rule | "
        "largest cost change (deterministic probes) |",
        "|---|---|---|---|---|",
    ]
    for c in data["candidates"]:
        options = ", ".join(f"`{k}={v}`" for k, v in c["controller_options"].items())
        lines.append(
            f"| {c['settings']} | {options} | {'yes' if c['admissible'] else 'no'} | "
            f"{'; '.join(c['violations']) or 'none'} | "
            f"{100 * c['largest_relative_cost_change']:.2f} % |"
        )
    text = "\n".join(lines) + "\n\n"
    text += (
        f"Reference: `{data['reference']}` at the shipped rates ({data['probes_per_candidate']} "
        "probes per candidate; the rule, the rates sweep's, is in the file). Shipped: the "
        "contact regularisation dropped, the equalities still eliminated by placo's QR.\n\n"
    )
    return text + _source(path, command)


def speed() -> str:
    path = RESULTS / "speed" / "speed.json"
    s = _load(path)
    if s is None:
        return _missing(
            path, "python benchmarks/speed.py --out benchmarks/results/speed/speed.json"
        )
    prev = s["previous_qp"]
    lines = [
        "| figure | value |",
        "|---|---|",
        f"| episode (`{s['scenario']}`, {s['episode_robot_time_s']:g} s of robot time) | "
        f"{s['episode_wall_s']:.2f} s wall, {s['faster_than_real_time']:.1f}x real time "
        f"(target 5.5x; previous QP settings {prev['faster_than_real_time']:.1f}x) |",
        f"| per control tick | {s['tick_ms']:.3f} ms: QP {s['qp_ms']:.3f}, physics "
        f"{s['physics_ms']:.3f}, glue {s['glue_ms']:.3f} |",
        f"| tick with the previous QP settings, same run | {prev['tick_ms']:.3f} ms: the shipped "
        f"one {s['tick_speedup_vs_previous_qp']:.2f}x faster (target 1.25x) |",
        f"| placo's own calls (solve, kinematics) | {s['placo_ms_per_tick']:.3f} ms, "
        f"{100 * s['placo_share_of_tick']:.0f} % of the tick |",
        f"| glue share (loop; with the controller's own Python) | {100 * s['glue_share']:.0f} %; "
        f"{100 * s['all_python_glue_share']:.0f} % |",
        f"| settle ticks simulated per episode | {s['settle_ticks_simulated_per_episode']} |",
    ]
    if "versus" in s:
        v = s["versus"]
        lines.append(
            f"| tick against revision `{v['baseline']}` (fresh processes, {v['rounds']} rounds "
            f"in alternation) | {v['median_tick_ms']['current']:.3f} ms against "
            f"{v['median_tick_ms']['baseline']:.3f} ms: {1 / v['ratio']:.2f}x faster |"
        )
    if "speedup_vs_serial" in s.get("throughput", {}).get("process_2", {}):
        t = s["throughput"]
        lines.append(
            f"| population of {t['population']} on 2 worker processes | "
            f"{t['process_2']['speedup_vs_serial']:.2f}x serial, the same costs: "
            f"{t['process_2']['same_costs_as_serial']} |"
        )
    text = "\n".join(lines) + "\n\n"
    for env_id, a in s.get("qp_anatomy", {}).items():
        if "error" in a:
            continue
        size = a["size"]
        rows = ", ".join(f"{k} {n}" for k, n in size["soft_rows"].items())
        text += (
            f"The QP of {a['robot']} (`{env_id}`'s tasks): {size['variables']} variables, "
            f"{size['hard_equalities']} hard equalities, {size['inequalities']} inequalities, "
            f"{size['soft_rows_total']} soft rows ({rows}). One solve takes "
            f"{a['rest']['solve_us']:.0f} us at rest and {a['end_of_action_0']['solve_us']:.0f} "
            "us at the end of action 0's episode. Each source's cost [us]: the shipped solve "
            "less one without the source, or with the other setting, at rest / at the end "
            "(positive: the shipped QP pays that much for it; negative: the other setting costs "
            "more):\n\n"
        )
        text += "| source | at rest | at the end |\n|---|---|---|\n"
        for name, us in a["rest"]["marginal_cost_us"].items():
            end = a["end_of_action_0"]["marginal_cost_us"][name]
            text += f"| {name} | {us:+.0f} | {end:+.0f} |\n"
        text += "\n"
    return text + _source(path, SPEED)


def main_job() -> str:
    path = RESULTS / "main_job" / "main_job.json"
    command = "python benchmarks/main_job.py"
    data = _load(path)
    if data is None:
        return _missing(path, command)
    lines = [
        "| id | seed | found | rollouts | wall [s] | cost before -> after | time to reach [s] "
        "| final errors [cm] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in data["runs"]:
        found = f"yes, rollout {r['rollouts_to_success']}" if r["success"] else "no"
        lines.append(
            f"| `{r['id']}` | {r['seed']} | {found} | {r['rollouts']} | {r['wall_s']:.0f} "
            f"| {r['initial_cost']:.4g} -> {r['result_cost']:.4g} "
            f"| {_per_task(r['time_to_reach'])} | {_per_task(r['final_errors'], _cm)} |"
        )
    summary = [
        "| id | runs | solved | median rollouts to success | median wall time to success [s] |",
        "|---|---|---|---|---|",
    ]
    for env_id, s in data["summary"].items():
        rollouts = s["median_rollouts_to_success"]
        wall = s["median_wall_s_to_success"]
        summary.append(
            f"| `{env_id}` | {s['runs']} | {s['successes']} "
            f"| {'-' if rollouts is None else f'{rollouts:g}'} "
            f"| {'-' if wall is None else f'{wall:.0f}'} |"
        )
    head = (
        "Each row is `mtof optimize ID --seed S` on its defaults (the wall time is the whole "
        "command's, on this 2-core machine; the result is the best evaluated action, a success "
        "before a failure).\n\n"
    )
    return head + "\n".join(summary) + "\n\n" + "\n".join(lines) + "\n\n" + _source(path, command)


def paper() -> str:
    path = RESULTS / "paper" / "summaries.json"
    data = _load(path)
    if data is None:
        return _missing(path, "python benchmarks/reproduce_paper.py")
    lines = [
        "| run | solution | success | time to reach [s] | errors at own end time [cm] "
        "| final errors [cm] | compatible |",
        "|---|---|---|---|---|---|---|",
    ]
    for run, cases in data.items():
        for case in ("fitted", "optimised", "restored", "left_alone", "right_alone"):
            r = cases.get(case)
            if r is None:
                continue
            ttr = _per_task(r["time_to_reach"])
            at_end = _per_task(r["errors_at_end_time"], _cm)
            final = _per_task(r["final_errors"], _cm)
            label = {"optimised": "final mean (the result)", "restored": "mean + restore"}.get(
                case, case.replace("_", " ")
            )
            lines.append(
                f"| {run} | {label} | {'yes' if r['success'] else 'no'} | {ttr} | {at_end} | "
                f"{final} | {r['compatible']} |"
            )
    figures = "".join(
        f"![{name}](figures/{name}.png)\n"
        for name in ("fig4_torso", "fig5_costs", "fig6_configuration", "fig7_distance")
        if (ROOT / "docs" / "figures" / f"{name}.png").is_file()
    )
    text = "\n".join(lines) + "\n\n" + _source(path, "python benchmarks/reproduce_paper.py")
    return text + "\n" + figures


#: How the tables name the package's optimisers.
NAMES = {"pibb": "PI^BB", "cmaes": "CMA-ES", "random": "random search"}


def paper_v2() -> str:
    path = RESULTS / "paper_v2" / "paper_v2.json"
    command = "python benchmarks/reproduce_paper_v2.py"
    data = _load(path)
    if data is None:
        return _missing(path, command)
    s = data["settings"]
    lines = [
        f"{NAMES.get(s['optimizer'], s['optimizer'])} as the reproduction ran it "
        f"({s['updates']} updates of {s['popsize']}, "
        "no stop on success), each seed judged twice by its scenario's success rule: the final "
        "mean (the paper's result) and the best evaluated action (the package's).\n",
        "| test case | final means that succeed | best actions that succeed "
        "| final means compatible | median rollout of the first success |",
        "|---|---|---|---|---|",
    ]
    for c in data["summary"].values():
        first = c["median_first_success_rollout"]
        lines.append(
            f"| `{c['id']}` | {c['mean_successes']} of {c['runs']} | {c['best_successes']} of "
            f"{c['runs']} | {c['mean_compatible']} of {c['runs']} | "
            f"{'-' if first is None else f'{first:.0f}'} |"
        )
    lines += [
        "",
        "| test case | seed | solution | success | time to reach [s] | final errors [cm] "
        "| cost | compatible |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in data["runs"]:
        for solution, label in (("mean", "final mean"), ("best", "best evaluated")):
            x = r[solution]
            if solution == "best":
                label += f" (rollout {x['rollout']})"
            lines.append(
                f"| `{r['id']}` | {r['seed']} | {label} | {'yes' if x['success'] else 'no'} | "
                f"{_per_task(x['time_to_reach'])} | {_per_task(x['final_errors'], _cm)} | "
                f"{x['cost']:.4g} | {x['compatible']} |"
            )
    figures = "".join(
        f"![{name}](figures/v2/{name}.png)\n"
        for name in ("fig5_costs", "fig6_configuration", "fig7_distance")
        if (ROOT / "docs" / "figures" / "v2" / f"{name}.png").is_file()
    )
    return "\n".join(lines) + "\n\n" + _source(path, command) + "\n" + figures


def _measured(d: dict) -> str:
    """What a criteria demonstration compared, in a few words."""
    if "energy" in d:
        return f"energy {d['energy']:.4f} against {d['energy_eq10_alone']:.4f} with eq. 10 alone"
    if "min_support_margin" in d:
        return (
            f"CoP margin {_cm(d['min_support_margin'])} cm against "
            f"{_cm(d['min_support_margin_without_balance'])} cm without balance"
        )
    if "right_error_at_3s" in d:
        return (
            f"right palm {_cm(d['right_error_at_3s'])} cm from its goal at 3 s "
            f"({_cm(d['eq10_alone'])} cm with eq. 10 alone)"
        )
    return f"at the end times [cm]: {_per_task(d['errors_at_end_time'], _cm)}"


def criteria() -> str:
    path = RESULTS / "criteria" / "criteria.json"
    data = _load(path)
    if data is None:
        return _missing(path, "python benchmarks/criteria.py")
    best = data.get("demonstrations_best", {})
    lines = [
        "Judged on each run's final mean; beside, the same demonstrations judged on each run's "
        "best sample told.\n",
        "| demonstration | holds (final mean) | measured (final mean) | holds (best sample) |",
        "|---|---|---|---|",
    ]
    for name, d in data["demonstrations"].items():
        other = best.get(name)
        beside = "-" if other is None else ("yes" if other["holds"] else "no")
        lines.append(f"| {name} | {'yes' if d['holds'] else 'no'} | {_measured(d)} | {beside} |")
    return "\n".join(lines) + "\n\n" + _source(path, "python benchmarks/criteria.py")


def _ert(e: dict) -> str:
    """``74 [60, 110]`` from an ERT entry (- where unreached, an open bound where infinite)."""
    if e["ert"] is None:
        return "-"
    high = "inf" if e["high"] is None else f"{e['high']:.0f}"
    return f"{e['ert']:.0f} [{e['low']:.0f}, {high}]"


def _systems(s: dict) -> str:
    """Each operating system's runs, and the replays that checked it (the first: the reference)."""
    out = []
    for name, runs in s["systems"].items():
        r = s["replays"].get(name)
        check = f"replayed bit for bit {r['equal']} of {r['replays']}" if r else "the reference"
        out.append(f"{name}: {runs} runs, {check}")
    return "; ".join(out)


def suite() -> str:
    path = RESULTS / "suite" / "summary.json"
    s = _load(path)
    if s is None:
        return _missing(path, "python benchmarks/suite.py")
    text = (
        f"THE SUITE (`benchmarks/suite.py`, written before its runs): the v3 ids, 5 accepted "
        f"instances x 2 seed indices, 5 optimisers, popsize 8, at most 400 rollouts. Runs "
        f"finished: {s['runs_finished']} of {s['runs_planned']}; platforms: "
        + "; ".join(f"{k} ({v} runs)" for k, v in s["platforms"].items())
        + f" (operating systems, one per boot of the machine: {_systems(s)}"
        + f"); {s['simulated_hours']:.1f} simulated CPU hours, {s['memo_hits']} rollouts answered "
        "from a block's memo (the same action simulated by another optimiser of the block). "
        f"Targets per instance: the ladder's {s['rungs']} rungs (30 costs log-spaced from action "
        "0's down to half the compatibility threshold, and the threshold itself; a run's rungs "
        "reached are counted from the top) and the success rule.\n\n"
    )
    for name, group in s["groups"].items():
        rows = [
            f"**{name}**\n",
            "| optimiser | runs | ECDF area | rungs reached (median, most) | "
            "success: reached, ERT [95 %] | compatibility: reached, ERT [95 %] |",
            "|---|---|---|---|---|---|",
        ]
        for opt, m in sorted(group["optimizers"].items(), key=lambda kv: -kv[1]["auc"]):
            rows.append(
                f"| {opt} | {m['runs']} | {m['auc']:.3f} | {m['rungs_reached'][0]:g}, "
                f"{m['rungs_reached'][1]} of {s['rungs']} | {100 * m['success_fraction']:.0f} %, "
                f"{_ert(m['ert_success'])} | {100 * m['compatibility_fraction']:.0f} %, "
                f"{_ert(m['ert_compatibility'])} |"
            )
        if group["tests"]:
            rows += ["", "| pair | pairs | a / b better | median area difference | p (Holm) |"]
            rows.append("|---|---|---|---|---|")
            rows += [
                f"| {t['a']} vs {t['b']} | {t['pairs']} | {t['a_better']} / {t['b_better']} | "
                f"{t['median_difference']:+.3f} | {t['p']:.2g} ({t['p_holm']:.2g}) |"
                for t in group["tests"]
            ]
        text += "\n".join(rows) + "\n\n"
    picks = "; ".join(
        f"{o}: " + ", ".join(f"{a} ({n})" for a, n in d.items()) for o, d in s["algorithms"].items()
    )
    lo, hi = s["start_spread"]
    text += (
        "ERT: rollouts of every run (an unreached run at what it spent) over the runs that "
        "reached the target, with a percentile bootstrap over the runs. The tests: Wilcoxon "
        "signed-rank on each run's ECDF area, paired by instance and seed index (and scenario, "
        "pooled), Holm over the optimiser pairs of each table.\n\n"
        f"Concrete algorithms: {picks}. IPOP restarts: {s['ipop_restarts']}. First-population "
        f"spread over the recommended sigma: {lo:.3f} to {hi:.3f}.\n\n"
        "![ECDF](../benchmarks/results/suite/ecdf.png)\n\n"
    )
    return text + _source(path, "python benchmarks/suite.py")


def suite_v1() -> str:
    path = RESULTS / "suite_v1" / "summary.json"
    s = _load(path)
    if s is None:
        return _missing(path, "python benchmarks/suite_v1.py")
    budgets = list(next(iter(s["solved_fraction"].values())))
    tiers = [t for t in next(iter(s["auc"].values())) if t != "all"]
    in_tier = {t: sorted(k for k, v in s["scenarios"].items() if v == t) for t in tiers}
    lines = [
        "| optimiser | ECDF area | "
        + " | ".join(f"area, {t}" for t in tiers)
        + (" | " if tiers else "")
        + " | ".join(f"solved at {b}" for b in budgets)
        + " |",
        "|---|---|" + "---|" * (len(tiers) + len(budgets)),
    ]
    for opt, area in sorted(s["auc"].items(), key=lambda kv: -kv[1]["all"]):
        cells = [f"{area[t]:.3f}" for t in tiers]
        cells += [f"{100 * s['solved_fraction'][opt][b]:.0f} %" for b in budgets]
        lines.append(f"| {opt} | {area['all']:.3f} | " + " | ".join(cells) + " |")
    if tiers:
        lines.append("")
        lines.append(
            'Tiers (by the fraction of random actions that succeed, section "Scenarios"): '
            + "; ".join(f"{t}: " + ", ".join(f"`{k}`" for k in in_tier[t]) for t in tiers)
            + "."
        )
    ert = _load(RESULTS / "suite_v1" / "ert.csv")
    text = "\n".join(lines) + "\n\n![ECDF](../benchmarks/results/suite_v1/ecdf.png)\n\n"
    if ert is not None:
        table = [
            "| scenario | optimiser | successes / runs | ERT [rollouts] |",
            "|---|---|---|---|",
        ]
        for _, r in ert.iterrows():
            e = "-" if pd.isna(r["ert_rollouts"]) else f"{r['ert_rollouts']:.0f}"
            table.append(
                f"| `{r['scenario']}` | {r['optimizer']} | {r['successes']}/{r['runs']} | {e} |"
            )
        text += "\n".join(table) + "\n\n"
    inst = _load(RESULTS / "suite_v1" / "instances.csv")
    if inst is not None:
        table = [
            "| scenario | instance | interference (action 0) | witness known | action 0 succeeds |",
            "|---|---|---|---|---|",
        ]
        for _, r in inst.iterrows():
            table.append(
                f"| `{r['scenario']}` | {r['instance']} | {r['interference']} | "
                f"{r['witness_known']} | {r.get('action0_success', '-')} |"
            )
        text += (
            "Instances (instance 1 is the shipped scenario; the others move its goals within "
            "3 cm, by the instance number alone; a witness is known for instance 1 from "
            "`envs/witnesses/`, for the others when a run of the suite succeeded):\n\n"
            + "\n".join(table)
            + "\n\n"
        )
    tests = [
        "| pair | triples | Wilcoxon p (runtimes) | median runtimes | McNemar p at each budget |",
        "|---|---|---|---|---|",
    ]

    def _p(entry: dict, key: str) -> str:  # raw p, and Holm's over the pairs when recorded
        holm = entry.get(f"{key}_holm")
        return f"{entry[key]:.2g}" + ("" if holm is None else f" (Holm {holm:.2g})")

    for t in s["tests"]:
        med = " / ".join(f"{v:.0f}" for v in t["median_runtime"].values())
        mcn = ", ".join(f"{b}: {_p(t[f'at_{b}'], 'mcnemar_p')}" for b in budgets)
        tests.append(
            f"| {t['a']} vs {t['b']} | {t['triples']} | {_p(t, 'wilcoxon_p')} | {med} | {mcn} |"
        )
    text += (
        "Pairwise tests over the (scenario, instance, seed) triples both optimisers finished (an "
        "unsolved run ranks after every solved one; median runtimes at twice the budget mean "
        "unsolved; Holm's adjustment is over the optimiser pairs of each test):\n\n"
        + "\n".join(tests)
        + "\n\n"
    )
    spread = s.get("start_spread_over_sigma")
    if spread:
        ranges = {opt: (min(v.values()), max(v.values())) for opt, v in spread.items()}
        cells = [
            f"{opt} {lo:.2f}" if hi - lo < 0.005 else f"{opt} {lo:.2f}-{hi:.2f}"
            for opt, (lo, hi) in ranges.items()
        ]
        text += (
            "The first population's spread (root mean square of its coordinates, seed 0) as a "
            "multiple of the scenario's recommended sigma, every optimiser given that sigma in "
            "its library's terms: " + ", ".join(cells) + ".\n\n"
        )
    text += (
        f"Runs finished: {s['runs_finished']} of {s['runs_planned']} planned; complete triples "
        f"(every optimiser finished): {s['complete_triples']}. CPU hours: {s['cpu_hours']:.1f}; "
        f"{s['cpu']}; {s['versions']}.\n\n"
    )
    return text + _source(path, "python benchmarks/suite_v1.py")


SECTIONS = (
    ("Scenarios", scenarios),
    ("Witnesses", witnesses),
    ("What the open ids' episodes end in", open_ids),
    ("The rates the simulation runs at", rates),
    ("The QP settings", qp_settings),
    ("Alignment of the cost with success: the design set of v2", alignment_design),
    ("Does the cost point at success? The held-out measurement of v2", alignment_heldout),
    ("Targets on the cost (v2)", targets),
    ("The main job's defaults, chosen by a rule", defaults),
    ("Speed", speed),
    ("The main job (README command 1)", main_job),
    ("Paper reproduction (section IV)", paper),
    ("Paper reproduction on v2: 5 seeds x 3 test cases", paper_v2),
    ("Criteria beyond eq. 10", criteria),
    ("The benchmark suite (v3 ids)", suite),
    ("The v1 benchmark suite", suite_v1),
)


def render() -> str:
    parts = [
        "# Results\n",
        "Generated by `python benchmarks/report.py` from the result files alone (a test checks "
        "that this page equals what the script writes). Each table says which solution of a "
        "run it judges: the final mean (the paper's result, and the v1 tables') or the best "
        "evaluated action (the package's result since v2's main job).\n",
    ]
    for title, section in SECTIONS:
        parts.append(f"## {title}\n\n{section()}")
    return "\n".join(parts)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--check", action="store_true", help="exit 1 if the page would change")
    args = parser.parse_args(argv)
    text = render()
    if args.check:
        return 0 if PAGE.is_file() and PAGE.read_text() == text else 1
    PAGE.write_text(text)
    print(PAGE)
    return 0


if __name__ == "__main__":
    sys.exit(main())
