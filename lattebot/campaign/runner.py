"""Running a campaign's episodes: a local pool or Ray, resumable, one whole record per episode.

``episodes.jsonl`` gets one line per finished episode, appended whole (one ``write`` of a complete
line, flushed and fsynced) by the one process that runs the campaign, so an interrupted campaign
keeps every finished record and ``--resume`` runs only the indices that are missing. A torn last line
(a power cut mid-write) is dropped on resume and that episode runs again.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import tempfile
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable

from lattebot.campaign.episode import LIGHT_FILES, kill_live, refused_record, run_episode
from lattebot.campaign.spec import Episode
from lattebot.errors import InputError


@dataclass(frozen=True)
class Options:
    """How each episode runs: latte simulation, video, keep heavy files, timeout (s), and the
    episode command (default ``python -m lattebot.campaign.episode``)."""

    latte: bool = True
    video: bool = False
    keep: bool = False
    timeout_s: float = 600.0
    command: tuple[str, ...] | None = None


def read_records(path: Path) -> dict[int, dict]:
    """Finished records by episode index; a torn or unreadable line is skipped (it runs again)."""
    out: dict[int, dict] = {}
    if not path.is_file():
        return out
    for line in path.read_text(errors="replace").splitlines():
        try:
            rec = json.loads(line)
            out[int(rec["index"])] = rec
        except (ValueError, KeyError, TypeError):
            continue
    return out


def _append(path: Path, rec: dict) -> None:
    line = (json.dumps(rec, sort_keys=True, default=float) + "\n").encode()
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
    try:
        os.write(fd, line)
        os.fsync(fd)
    finally:
        os.close(fd)


def _record(ep: Episode, result: dict) -> dict:
    return {"index": ep.index, "seed": ep.seed, "scenario": ep.values, **result}


def _episode_dir(out: Path, ep: Episode) -> Path:
    d = out / "episodes" / f"{ep.index:05d}"
    d.mkdir(parents=True, exist_ok=True)
    (d / "scenario.toml").write_text(ep.scenario_toml)
    return d


def _local(out: Path, todo: list[Episode], opts: Options, workers: int) -> Iterable[tuple[Episode, dict]]:
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = {pool.submit(run_episode, _episode_dir(out, ep), opts.latte, opts.video, opts.keep,
                               opts.timeout_s, list(opts.command) if opts.command else None): ep for ep in todo}
        pending = set(futures)
        try:
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for f in done:
                    yield futures[f], f.result()
        finally:
            for f in pending:
                f.cancel()
            kill_live()


def _ray_episode(index: int, scenario_toml: str, opts: Options) -> tuple[dict, dict[str, bytes]]:
    """A Ray task: the same episode process, in a scratch folder on whichever node runs it; the
    record and the light files come back by value (the heavy ones too with ``keep``)."""
    d = Path(tempfile.mkdtemp(prefix=f"lattebot-episode-{index:05d}-"))
    try:
        (d / "scenario.toml").write_text(scenario_toml)
        rec = run_episode(d, opts.latte, opts.video, opts.keep, opts.timeout_s,
                          list(opts.command) if opts.command else None)
        files = {f.name: f.read_bytes() for f in d.iterdir()
                 if f.is_file() and f.name != "scenario.toml" and (opts.keep or f.name in LIGHT_FILES)}
        return rec, files
    finally:
        shutil.rmtree(d, ignore_errors=True)


def check_ray_address(address: str) -> None:
    """``auto`` or HOST:PORT (or ray://HOST:PORT), else an :class:`InputError`."""
    if address != "auto" and not re.fullmatch(r"(ray://)?[A-Za-z0-9_.-]+:\d{1,5}", address):
        raise InputError(f"--ray {address[:80]!r} is not auto or a cluster address HOST:PORT (or ray://HOST:PORT)")


def init_ray(address: str, workers: int):  # type: ignore[no-untyped-def]
    """Connect to a Ray cluster (``auto``: the one this machine belongs to, else a local instance
    with ``workers`` CPUs); returns the ``ray`` module."""
    try:
        import ray
    except ImportError:
        raise InputError("--ray needs Ray: pip install 'lattebot[ray]'") from None
    check_ray_address(address)
    if ray.is_initialized():
        return ray
    if address == "auto":
        try:
            ray.init(address="auto", log_to_driver=False)
        except ConnectionError:
            ray.init(num_cpus=workers, log_to_driver=False, include_dashboard=False)
    else:
        try:
            ray.init(address=address, log_to_driver=False)
        except (ConnectionError, ValueError) as exc:
            raise InputError(f"--ray {address!r}: no Ray cluster there ({exc}); use auto or HOST:PORT") from None
    return ray


def _ray(out: Path, todo: list[Episode], opts: Options, address: str,
         workers: int) -> Iterable[tuple[Episode, dict]]:
    ray = init_ray(address, workers)
    task = ray.remote(num_cpus=1, max_retries=0)(_ray_episode)
    refs = {task.remote(ep.index, ep.scenario_toml, opts): ep for ep in todo}
    pending = list(refs)
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                ep = refs[ref]
                try:
                    rec, files = ray.get(ref)
                except Exception as exc:  # the Ray task itself died (its node, its worker)
                    from lattebot.campaign.episode import error_record

                    rec, files = error_record("error", f"the Ray task failed: {type(exc).__name__}", None), {}
                d = _episode_dir(out, ep)
                for name, data in files.items():
                    (d / name).write_bytes(data)
                yield ep, rec
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)


def run_campaign(out: Path, episodes: list[Episode], opts: Options, workers: int = 1, ray_address: str | None = None,
                 resume: bool = False, progress: bool = True,
                 on_record: Callable[[dict], None] | None = None) -> list[dict]:
    """Run the episodes not yet in ``out/episodes.jsonl`` and return every record, in index order."""
    out.mkdir(parents=True, exist_ok=True)
    path = out / "episodes.jsonl"
    done = read_records(path) if resume else {}
    if not resume and path.exists():
        raise InputError(f"{path} exists; use --resume to finish that campaign, or another --out")
    if resume and done:
        # rewrite without torn lines, so every line of the file is a whole record
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text("".join(json.dumps(done[i], sort_keys=True, default=float) + "\n" for i in sorted(done)))
        os.replace(tmp, path)
    wanted = {ep.index for ep in episodes}
    stale = sorted(set(done) - wanted)
    if stale:
        raise InputError(f"{path} holds episode {stale[0]}, which this campaign does not have; "
                         "resume with the campaign file that started it")
    for ep in episodes:
        if ep.index in done and done[ep.index].get("scenario") != json.loads(json.dumps(ep.values)):
            raise InputError(f"{path} holds another scenario for episode {ep.index} than this campaign draws; "
                             "resume with the campaign file and base scenario that started it")
    todo = [ep for ep in episodes if ep.index not in done]
    refused = [ep for ep in todo if ep.refused]
    todo = [ep for ep in todo if not ep.refused]
    served = sum(bool(r.get("success")) for r in done.values())
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(episodes), initial=len(done), desc="campaign", unit="ep", smoothing=0.0)

    def finish(ep: Episode, result: dict) -> None:
        nonlocal served
        rec = _record(ep, result)
        _append(path, rec)
        done[ep.index] = rec
        served += bool(rec["success"])
        if bar is not None:
            bar.set_postfix_str(f"served {served}/{len(done)} ({100 * served / len(done):.0f} %)")
            bar.update(1)
        if on_record is not None:
            on_record(rec)

    try:
        for ep in refused:
            finish(ep, {**refused_record(ep.refused), "wall_time_s": 0.0})
        if todo:
            it = (_ray(out, todo, opts, ray_address, workers) if ray_address
                  else _local(out, todo, opts, workers))
            for ep, result in it:
                finish(ep, result)
    finally:
        if bar is not None:
            bar.close()
    return [done[i] for i in sorted(done)]
