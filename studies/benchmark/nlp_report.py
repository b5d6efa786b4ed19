"""The NLP section of the report in Markdown: the uncompiled and the compiled comparison,
the IPOPT fallbacks per problem, and the sentences saying where a peer beats the toolkit."""

from __future__ import annotations

from typing import Any

from .baseline import SLSQP_OPTIONS
from .records import Row
from .sizes import Sizes
from .solves import FEASIBLE_TOLERANCE, SAME_OPTIMUM_J


def _toolkit(rows: list[Row], case: str, variant: str) -> Row | None:
    return next((r for r in rows if r.section == "nlp_toolkit" and r.case == case
                 and r.note.startswith(variant + ";")), None)


def _peer_cells(rows: list[Row], case: str, name: str) -> list[str]:
    """Peer time (of which verification), ratio to the toolkit's peer-starts call and to its
    user call, and the optimum's verdict."""
    explicit = next(r for r in rows if r.section == f"nlp_problem_{name}" and r.case == case)
    user = next(r for r in rows if r.section == f"nlp_user_{name}" and r.case == case)
    return [f"{explicit.reference_total_s:.4f} ({explicit.reference_verify_s:.4f})", f"{explicit.ratio:.2f}",
            f"{user.ratio:.2f}", explicit.note]


def _table(rows: list[Row], summary: dict[str, Any], compiled: bool) -> list[str]:
    suffix = "_jit" if compiled else ""
    peers = [p for p, f in summary["peers"].items() if f["compiled"] == compiled]
    head = "| problem | toolkit best (J) | toolkit, peers' starts s | toolkit as called s | IPOPT fallbacks | " + \
        " | ".join(f"{p} s (verification) | ratio | ratio as called | {p} optimum" for p in peers) + " |"
    lines = [head, "|---|---|---|---|---|" + "---|---|---|---|" * len(peers)]
    for case in summary["problems"]:
        explicit, user = _toolkit(rows, case, "explicit" + suffix), _toolkit(rows, case, "user" + suffix)
        k, n = summary["fallbacks"][case]["explicit" + suffix]
        ku, nu = summary["fallbacks"][case]["user" + suffix]
        cells = [case, f"{explicit.subject_value_J:.6f}", f"{explicit.subject_total_s:.4f}",
                 f"{user.subject_total_s:.4f}", f"{k} of {n}; as called {ku} of {nu}"]
        for p in peers:
            cells += _peer_cells(rows, case, p)
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def beaten_sentences(summary: dict[str, Any]) -> list[str]:
    """One sentence per peer that is faster than the toolkit on some problem, or finds a
    better optimum; empty when none does."""
    n = len(summary["problems"])
    out = []
    for name, f in summary["peers"].items():
        how = "compiled SQP" if f["compiled"] else "virtual machine"
        for kind, called in (("problem", "on the peers' starts"), ("user", "as a user calls it")):
            faster = f[kind]["faster_on"]
            if faster:
                out.append(f"The {name} peer is faster than the toolkit ({how}, {called}) on {len(faster)} of {n} "
                           f"problems (smallest ratio {f[kind]['min']:.2f}, median {f[kind]['median']:.2f}).")
        if f["problem"]["better_on"]:
            out.append(f"The {name} peer finds a better optimum than the toolkit on "
                       f"{', '.join(f['problem']['better_on'])}.")
    return out


def nlp_markdown(rows: list[Row], summary: dict[str, Any], sizes: Sizes) -> str:
    from admissible_energy.optim.verification import verifier

    lines = [
        "## 1. NLP solves: the toolkit against its peers",
        "",
        f"Problems: {', '.join(summary['problems'])}; indicator T_a, default platform. Every time is the fastest "
        f"of {sizes.repeats} runs uncompiled and of {sizes.compiled_repeats} compiled (a compiled run takes "
        "milliseconds), the toolkit's calls and the peers' runs of the same kind interleaved. Ratio = peer time / "
        "toolkit time (above 1: the toolkit is faster). All SLSQP runs use options "
        f"{SLSQP_OPTIONS}, the joint limits as bounds and the toolkit's constraints.",
        "",
        f"* **Toolkit, peers' starts**: `optimise(..., starts=S)` with the peers' {summary['n_starts']} starts "
        "(`optim.starts.default_starts`), no screening: every NLP (SQP with DAQP, IPOPT where the SQP does not "
        "converge) and the verification of its optimum (impact LCP by enumeration + constraints on one Pinocchio "
        "pass), in one call. **As called**: `optimise(platform, objective, angle)`: its grid search "
        f"(the screening grid in one mapped call, its best distinct feasible points polished until two agree, "
        f"the verification). The one-off CasADi build ({summary['build_s']:.2f} s per process) is excluded.",
        *(f"* **{p}**: {f['label']}." for p, f in summary["peers"].items()),
        "* **Every peer's time** is its solves plus the judge's verification of its solutions, best first by "
        "its own T_a until one passes (in brackets), as the toolkit's verification is in its time. The judge is "
        "the toolkit's own verification (`optim.verification.reevaluate`: one Pinocchio pass, the impact LCP "
        f"enumerated by {verifier()[1]}): T_a, feasible if the violation on Pinocchio points is at most "
        f"{FEASIBLE_TOLERANCE:g}; optima equal within {SAME_OPTIMUM_J:g} J. The check before the report is "
        "written refuses a peer whose verification is not in its time, or took less than half of one "
        "judgement (timed in the run).",
        "* **IPOPT fallbacks**: NLP solves in which IPOPT (never compiled) ran because the SQP did not converge, "
        "of all the call's NLP solves, counted in a separate untimed call. Called as a user calls it, the toolkit "
        "first retries the SQP from the next screened grid point; on explicit starts it has none in reserve.",
        "",
        "### Uncompiled against uncompiled (toolkit on CasADi's virtual machine; the naive and fd peers are "
        "Python with Pinocchio)",
        "",
        *_table(rows, summary, False),
        "",
    ]
    if summary["jit"]:
        lines += ["### Compiled against compiled (the toolkit's compiled SQP; peers compiled with the same "
                  "CasADi JIT options)", "", *_table(rows, summary, True), ""]
    else:
        lines += ["No C compiler: the compiled comparison is not measured.", ""]
    tk = summary["toolkit"]
    lines += ["Toolkit per problem: " + "; ".join(
        f"{variant}: mean {sum(t) / len(t):.4f} s, slowest {max(t):.4f} s" for variant, t in tk.items()) + ".", ""]
    beaten = beaten_sentences(summary)
    lines += ["**Where a peer beats the toolkit**: " + (" ".join(beaten) if beaten else "nowhere in this run."), ""]
    return "\n".join(lines)
