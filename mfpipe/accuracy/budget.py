"""`--budget SECONDS`: the combined setting with the lowest predicted error in a time, checked.

A candidate combines one setting of every sweep of the budget stack (kernel x format x SSAO
samples x shadow map, as the study swept them) with any frame count n the budget allows. Its
error is predicted from the measured marginals, squared effect-region errors adding up:

    e^2(combination, n) = e^2(w, n) + sum over sweeps s of [e^2(s, n) - e^2(w, n)] + sum of g_s^2

where w is the pipeline as written, e(s, n) the own-n RMSE of sweep s's setting against its own
limit (interpolated in log-log between the measured n, extrapolated with the last slope up to
EXTRAPOLATE times the largest), and g_s the gap between that limit and the most accurate
setting's (zero where the setting does not move the limit). Set-up and frame time add the same
way: w's plus each setting's difference from w. A candidate fits when its set-up plus n times
its slowest frame over the timing repeats is within budget / (1 + margin), the margin being its
frame time's spread over the repeats (max - min over the median, the widest of the combined
settings' spreads on either side of the combined median), at least MARGIN. The best
fit is then rendered (wall time from opening to the read-back); if that takes longer than the
budget, the search is repeated with the slowest predicted run capped at the overrun choice's
shrunk by the overshoot (budget / wall), and the next choice rendered (at most STEPS
renders, each reported), and the one that fits is measured against
the most accurate limit. Candidates whose predicted error is within the reference's noise
floor of the best (or TOLERANCE of it) and whose time ranges overlap the best's cannot be told
apart: they are named, and the simplest of them (fewest settings changed from the pipeline as
written, then the lower error) is the answer.
"""

from __future__ import annotations

import bisect
import itertools
import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np

from mfpipe import metrics, references
from mfpipe.accuracy.jobs import REFERENCE_FACTOR, Reference, make_reference
from mfpipe.accuracy.pareto import budget_stack
from mfpipe.accuracy.regions import effect_region
from mfpipe.accuracy.variants import OFF, at_size, reference_data, stacks, with_setting
from mfpipe.loader import load
from mfpipe.scheduler import Renderer
from mfpipe_schemas import Pipeline

MARGIN = 0.1
"""The least margin a prediction keeps under the budget: the slowest predicted run takes at
most budget / (1 + margin), margin its frame time's spread where that is larger."""
STEPS = 3
"""Renders of the check at most: a choice that overran is replaced by the next one."""
EXTRAPOLATE = 4
"""Frame counts up to this many times the largest measured n are considered."""
TOLERANCE = 0.05
"""Relative error difference under which two predictions are not told apart (at least)."""
NAMED = 5
"""Candidates within noise named in the answer (the rest counted)."""


@dataclass(frozen=True)
class Marginal:
    """One sweep's setting, as measured: own-n error by n, its limit gap, its timing."""

    errors: dict[int, float]
    gap: float
    setup: float
    frame: tuple[float, float, float]
    """Seconds per frame: median, min, max over the repeats."""


@dataclass(frozen=True)
class Choice:
    """A combined setting and n, with its predicted effect-region RMSE and seconds."""

    settings: tuple[tuple[str, str], ...]
    frames: int
    rmse: float
    seconds: float
    span: tuple[float, float]
    """Predicted seconds with the fastest and the slowest frame of the repeats."""
    changed: int
    """Settings that differ from the pipeline as written."""

    def words(self) -> str:
        """'kernel=halton format=rgba16f nearest m=4 ... n=96' (a label that names its option,
        such as m=4, stands alone)."""
        words = [v if "=" in v else f"{s}={v}" for s, v in self.settings]
        return " ".join(words) + f" n={self.frames}"


@dataclass
class Check:
    """The chosen setting rendered: wall seconds (set-up included) and effect-region error."""

    seconds: float
    rmse: float | None
    """None for a render that overran the budget (its error is not measured)."""
    reference_frames: int


@dataclass
class BudgetAnswer:
    """What --budget found on one backend."""

    backend: str
    stack: str
    budget: float
    choice: Choice | None = None
    near: list[Choice] = field(default_factory=list)
    candidates: int = 0
    check: Check | None = None
    costlier: bool = True
    """Whether the study swept options costlier than as written (its most accurate limit)."""
    overran: list[tuple[Choice, float]] = field(default_factory=list)
    """Earlier choices whose check render took longer than the budget, with its seconds."""

    def lines(self) -> list[str]:
        """The answer in words: the choice, the checks that overran, the check, the near ones."""
        where = f"{self.backend}, {self.stack}"
        if self.choice is None:
            return [f"{where}: no combined setting fits in {self.budget:g} s", *self._overran()]
        c = self.choice
        lines = [
            f"{where}, within {self.budget:g} s: {c.words()} (predicted {c.seconds:.3f} s "
            f"[{c.span[0]:.3f}-{c.span[1]:.3f}], effect-region RMSE {c.rmse:.4f}, "
            f"PSNR {metrics.psnr_of(c.rmse):.1f} dB; {self.candidates} candidates)"
        ]
        lines.extend(self._overran())
        if self.check is not None:
            lines.append(self._checked(self.check))
        if self.near:
            named = "; ".join(n.words() for n in self.near[:NAMED])
            more = f" and {len(self.near) - NAMED} more" if len(self.near) > NAMED else ""
            lines.append(f"  within noise of it (the simplest is chosen): {named}{more}")
        return lines

    def _overran(self) -> list[str]:
        """A line per earlier choice whose check overran the budget."""
        return [
            f"  stepped down from {earlier.words()}: its check took {seconds:.3f} s wall, "
            f"over the {self.budget:g} s budget"
            for earlier, seconds in self.overran
        ]

    def _checked(self, k: Check) -> str:
        """The check's line: wall seconds against the budget, and its error."""
        verdict = "fits" if k.seconds <= self.budget else "DOES NOT FIT"
        line = (
            f"  checked: {k.seconds:.3f} s wall including set-up vs the {self.budget:g} s "
            f"budget ({verdict})"
        )
        if k.rmse is None:
            return line + f"; no choice fitted after {STEPS} renders"
        return line + (
            f", RMSE {k.rmse:.4f} ({metrics.psnr_of(k.rmse):.1f} dB) against the most accurate "
            f"limit ({k.reference_frames} frames)"
        )


def _pick(rows: list[dict], **where: object) -> list[dict]:
    return [r for r in rows if all(r[k] == v for k, v in where.items())]


def marginals(report, backend: str, stack: str) -> dict[str, dict[str, Marginal]]:
    """Per sweep of the stack, per setting (`off` aside): what the study measured."""
    rows = _pick(report.rows, backend=backend, stack=stack, mode="own", region="effect")
    rows = [r for r in rows if r["truth"] == "convergence" and r["reference"] == "converged"]
    gaps = {
        (g["sweep"], g["setting"]): g["rmse"]
        for g in report.meta.get("limit_gaps", [])
        if (g["backend"], g["stack"], g["region"]) == (backend, stack, "effect")
    }
    out: dict[str, dict[str, Marginal]] = {}
    for r in rows:
        if r["setting"] == OFF or r.get("frame_ms_median") is None or math.isnan(r["rmse"]):
            continue
        mine = out.setdefault(r["sweep"], {})
        if r["setting"] not in mine:
            frame = tuple(r[f"frame_ms_{k}"] / 1000 for k in ("median", "min", "max"))
            gap = gaps.get((r["sweep"], r["setting"]), 0.0)
            mine[r["setting"]] = Marginal({}, gap, r["setup_seconds"], frame)  # type: ignore[arg-type]
        mine[r["setting"]].errors[r["frames"]] = r["rmse"]
    return out


def error_at(errors: dict[int, float], n: float) -> float:
    """RMSE at n, log-log interpolated between measured counts (last slope beyond them)."""
    counts = sorted(errors)
    if n <= counts[0] or len(counts) == 1:
        return errors[counts[0]] if n <= counts[0] else errors[counts[-1]]
    i = min(max(bisect.bisect_left(counts, n), 1), len(counts) - 1)
    a, b = counts[i - 1], counts[i]
    ea, eb = max(errors[a], 1e-12), max(errors[b], 1e-12)
    slope = math.log(eb / ea) / math.log(b / a)
    return ea * math.exp(slope * math.log(n / a))


def _written(report, backend: str, stack: str, sweeps: dict) -> dict[str, str]:
    """Per sweep, the setting that is the pipeline as written."""
    text = report.meta["as_written"][stack]
    found: dict[str, str] = {}
    for r in _pick(report.rows, backend=backend, stack=stack, settings=text):
        if r["sweep"] in sweeps and r["setting"] != OFF:
            found.setdefault(r["sweep"], r["setting"])
    return found


def _predict(
    combo: dict[str, Marginal], written: dict[str, Marginal], budget: float, cap: float
) -> list:
    """(n, rmse, seconds, lowest, highest) for each n of the combination whose slowest run fits
    budget / (1 + margin) and cap."""
    base = next(iter(written.values()))
    setup = base.setup + sum(m.setup - written[s].setup for s, m in combo.items())
    median = max(
        base.frame[0] + sum(m.frame[0] - written[s].frame[0] for s, m in combo.items()), 1e-6
    )
    # sums of differences of noisy extremes can cross: the spread is the widest component's
    spread = max((m.frame[2] - m.frame[1]) / m.frame[0] for m in (base, *combo.values()))
    frame = [median, median * max(1 - spread / 2, 0.0), median * (1 + spread / 2)]
    margin = max(MARGIN, spread)  # (max - min) / median
    most = math.floor((min(budget / (1 + margin), cap) - setup) / frame[2])
    measured = sorted(base.errors)
    most = min(most, EXTRAPOLATE * measured[-1])
    if most < 1:
        return []
    out = []
    for n in sorted({*(c for c in measured if c <= most), most}):
        square = error_at(base.errors, n) ** 2
        for s, m in combo.items():
            square += error_at(m.errors, n) ** 2 - error_at(written[s].errors, n) ** 2 + m.gap**2
        rmse = math.sqrt(max(square, 0.0))
        out.append((n, rmse, setup + n * frame[0], setup + n * frame[1], setup + n * frame[2]))
    return out


def search(report, backend: str, stack: str, budget: float, cap: float = math.inf) -> BudgetAnswer:
    """Every combination of the stack's swept settings and every n that fits the budget (and
    whose slowest predicted run is within cap, which a check that overran sets); the answer's
    choice is the simplest of those within noise of the lowest predicted error."""
    answer = BudgetAnswer(backend, stack, budget, costlier=report.meta.get("costlier", True))
    measured = marginals(report, backend, stack)
    written_names = _written(report, backend, stack, measured)
    if not measured or set(written_names) != set(measured):
        return answer
    written = {s: measured[s][name] for s, name in written_names.items()}
    sweeps = list(measured)
    choices = []
    for names in itertools.product(*(list(measured[s]) for s in sweeps)):
        combo = {s: measured[s][name] for s, name in zip(sweeps, names, strict=True)}
        changed = sum(name != written_names[s] for s, name in zip(sweeps, names, strict=True))
        labels = tuple(zip(sweeps, names, strict=True))
        for n, rmse, seconds, low, high in _predict(combo, written, budget, cap):
            choices.append(Choice(labels, n, rmse, seconds, (low, high), changed))
    if not choices:
        return answer
    best = min(choices, key=lambda c: (c.rmse, c.seconds))
    floor = _floor(report, backend, stack)
    tolerance = max(floor, TOLERANCE * best.rmse)
    near = [
        c
        for c in choices
        if c is best
        or (
            c.rmse - best.rmse <= tolerance
            and c.span[0] <= best.span[1]
            and best.span[0] <= c.span[1]
        )
    ]
    near.sort(key=lambda c: (c.changed, c.rmse, c.seconds))
    answer.choice, answer.candidates = near[0], len(choices)
    answer.near = [
        c for c in near[1:] if c.settings != near[0].settings or c.frames != near[0].frames
    ]
    return answer


def _floor(report, backend: str, stack: str) -> float:
    """The noise floor (RMSE) of the stack's converged reference on the effect region."""
    found = [
        f["rmse"]
        for f in report.meta.get("floors", [])
        if (f["backend"], f["stack"], f["reference"], f["region"])
        == (backend, stack, "converged", "effect")
        and not math.isnan(f["rmse"])
    ]
    return min(found) if found else 0.0


def _chosen(answer: BudgetAnswer, pipeline: Pipeline) -> dict:
    """The pipeline data of the answer's combined setting (its frames aside)."""
    assert answer.choice is not None
    chosen = stacks(pipeline)[answer.stack]
    for sweep, setting in answer.choice.settings:
        chosen = with_setting(chosen, sweep, setting)
    return chosen


def timed_render(answer: BudgetAnswer, pipeline: Pipeline) -> tuple[float, np.ndarray]:
    """Render the chosen setting: wall seconds from opening to the read-back, and the image."""
    assert answer.choice is not None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        started = time.perf_counter()
        data = {**_chosen(answer, pipeline), "frames": answer.choice.frames}
        with Renderer(data, answer.backend) as renderer:
            renderer.run()
            image = renderer.image()
        return time.perf_counter() - started, image


def check(
    answer: BudgetAnswer,
    pipeline: Pipeline,
    region_frames: int,
    use_cache: bool = True,
    rendered: tuple[float, np.ndarray] | None = None,
) -> Check:
    """Render the chosen setting (or take its render), time it from opening to the read-back,
    and measure its effect-region RMSE against the most accurate limit (REFERENCE_FACTOR
    times its n; the region from the study's references of region_frames frames)."""
    assert answer.choice is not None
    seconds, image = rendered or timed_render(answer, pipeline)
    data = stacks(pipeline)[answer.stack]
    frames = REFERENCE_FACTOR * answer.choice.frames
    best = load(reference_data(data, answer.costlier))
    limit = references.converged_pair(best, answer.backend, frames, use_cache)
    mask = _region(answer.backend, data, region_frames, use_cache)
    squared = (image[..., :3].astype(np.float64) - limit.image[..., :3]) ** 2
    return Check(seconds, math.sqrt(metrics.masked_mean(squared, mask)), frames)


def checked(
    report,
    backend: str,
    stack: str,
    seconds: float,
    pipeline: Pipeline,
    region_frames: int,
    use_cache: bool = True,
) -> BudgetAnswer:
    """The budget's answer, rendered: a choice whose render overran the budget is replaced by
    the search's answer with its slowest run capped by the overshoot (at most STEPS renders); the
    one that fits is measured against the most accurate limit."""
    answer = search(report, backend, stack, seconds)
    overran: list[tuple[Choice, float]] = []
    while answer.choice is not None:
        wall, image = timed_render(answer, pipeline)
        if wall <= seconds or len(overran) + 1 == STEPS:
            fits = wall <= seconds
            rendered = (wall, image)
            answer.check = (
                check(answer, pipeline, region_frames, use_cache, rendered)
                if fits
                else Check(wall, None, 0)
            )
            break
        overran.append((answer.choice, wall))
        cap = answer.choice.span[1] * seconds / wall  # its prediction was that much too low
        answer = search(report, backend, stack, seconds, cap)
    answer.overran = overran
    return answer


def _region(backend: str, data: dict, frames: int, use_cache: bool) -> np.ndarray:
    """The stack's effect region from converged renders of each effect alone and of none."""
    bare = make_reference(
        Reference("converged", backend, {**data, "effects": []}, frames), use_cache
    )
    pairs = []
    for effect in data["effects"]:
        alone = Reference("converged", backend, {**data, "effects": [effect]}, frames)
        pairs.append((make_reference(alone, use_cache).image, bare.image))  # type: ignore[union-attr]
    return effect_region(pairs)


def budget_answers(
    report, seconds: float, pipeline: Pipeline, render: bool = True, use_cache: bool = True
) -> list[BudgetAnswer]:
    """Per backend of the study, the budget's answer for the budget stack (checked by renders
    when render is True, see checked); pipeline is the study's, at the size the report names."""
    stack = budget_stack(report.rows)
    pipeline = at_size(pipeline, tuple(report.meta["size"]))
    region_frames = max(report.meta["reference_frames"])
    out = []
    for backend in dict.fromkeys(r["backend"] for r in report.rows):
        if render:
            out.append(checked(report, backend, stack, seconds, pipeline, region_frames, use_cache))
        else:
            out.append(search(report, backend, stack, seconds))
    return out
