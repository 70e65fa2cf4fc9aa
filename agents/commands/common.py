"""What the command-line programs share: the parser, checks of their arguments that end in one
argparse error line (exit status 2) before any work, and progress bars."""

from __future__ import annotations

import argparse
import ast
import json
import re
import sys
from pathlib import Path


def make_parser(doc: str) -> argparse.ArgumentParser:
    """A parser described by the first paragraph of ``doc`` whose ``--help`` shows defaults."""
    return argparse.ArgumentParser(description=doc.split("\n\n")[0],
                                   formatter_class=argparse.ArgumentDefaultsHelpFormatter)


def add_quiet(parser: argparse.ArgumentParser) -> None:
    """``--quiet``: no progress bars (they go to stderr, and only to a terminal)."""
    parser.add_argument("--quiet", action="store_true", help="no progress bars")


def one_line(err: BaseException) -> str:
    """An exception's message on one line."""
    return " ".join(str(err).split())


def parse_kwargs(text: str) -> dict:
    """Keyword arguments written as a JSON object (``'{"episode_s": 2.0}'``) or as rl-zoo3's
    ``key:value`` pairs separated by spaces (``'episode_s:2.0 braking:True
    action_mode:torque'``; a value is a Python literal, JSON's ``true``/``false``/``null``, or
    else a bare string). Raises ValueError saying what is malformed."""
    text = text.strip()
    if not text:
        return {}
    if text.startswith("{"):
        try:
            value = json.loads(text)
        except json.JSONDecodeError as err:
            raise ValueError(f"not a JSON object ({err})") from None
        if not isinstance(value, dict):
            raise ValueError(f"not a JSON object: {text!r}")
        return value
    out = {}
    for item in re.split(r"\s+(?=[A-Za-z_]\w*:)", text):
        key, sep, raw = item.partition(":")
        if not sep or not key.isidentifier():
            raise ValueError(f"{item!r} is neither a JSON object nor key:value pairs")
        try:
            out[key] = ast.literal_eval(raw.strip())
        except (ValueError, SyntaxError):
            try:
                out[key] = json.loads(raw)
            except json.JSONDecodeError:
                out[key] = raw.strip()
    return out


def kwargs_arg(parser: argparse.ArgumentParser, flag: str, text: str) -> dict:
    """:func:`parse_kwargs` of ``text``, or a parser error naming ``flag``."""
    try:
        return parse_kwargs(text)
    except ValueError as err:
        parser.error(f"{flag}: {err}")


def check_env(parser: argparse.ArgumentParser, flag: str, env_kwargs: dict, **fixed) -> None:
    """Makes the env once with ``env_kwargs`` (the user's, from ``flag``) and ``fixed`` (what
    the command sets itself, e.g. ``scenario``); a parser error naming ``flag`` if it names one
    of ``fixed`` or the env refuses them (an unknown argument, a value out of range)."""
    from agents.evaluate import make_benchmark_env

    clash = sorted(set(env_kwargs) & set(fixed))
    if clash:
        own = [f"--{k.replace('_', '-')}" for k in clash
               if any(a.dest == k for a in parser._actions)]
        parser.error(f"{flag}: {clash} are set by the command itself"
                     + (f" (use {', '.join(own)})" if own else ""))
    try:
        make_benchmark_env(**fixed, **env_kwargs).close()
    except (TypeError, ValueError) as err:
        parser.error(f"{flag}: {one_line(err)}")


def scenario_arg(parser: argparse.ArgumentParser, flag: str, name: str) -> str:
    """``name`` as a scenario name of the env (any case), or a parser error listing them."""
    from ev_srm_env.reference import SCENARIOS

    valid = ["random", *sorted(SCENARIOS)]
    if name.lower() not in valid:
        parser.error(f"{flag}: unknown scenario {name!r}; use one of {', '.join(valid)}")
    return name.lower()


def policy_arg(parser: argparse.ArgumentParser, flag: str, spec: str):
    """A policy for :func:`agents.evaluate.evaluate` from a command-line word: a baseline name
    (any case, returned lower-case), ``agent`` (the shipped one) or a model file or run folder
    in any layout of :func:`agents.evaluate.find_model` (returned loaded, as
    :class:`~agents.evaluate.SB3Policy`); else a parser error naming ``flag``."""
    from agents.baselines import BASELINES
    from agents.evaluate import SHIPPED_AGENT, SB3Policy, baseline_name

    if baseline_name(spec):
        return baseline_name(spec)
    path = SHIPPED_AGENT if spec.lower() == "agent" else Path(spec)
    if not path.exists() and (spec.endswith(".zip") or "/" in spec or "\\" in spec):
        parser.error(f"{flag}: no model file or run folder at {spec}")
    if not path.exists():
        parser.error(f"{flag}: {spec!r} is neither a baseline ({', '.join(sorted(BASELINES))}, "
                     f"agent) nor a model file or run folder")
    try:
        return SB3Policy(path)
    except ValueError as err:
        parser.error(f"{flag}: {one_line(err)}")


class _NoBar:
    """What a core install (no tqdm) shows: nothing."""

    def update(self, n: int = 1) -> None:
        pass

    def set_description(self, desc: str) -> None:
        pass

    def close(self) -> None:
        pass


def progress(total: int, desc: str, quiet: bool = False, unit: str = "episode"):
    """A tqdm bar of ``total`` ``unit`` on stderr; none with ``quiet``, when stderr is no
    terminal (tqdm's ``disable=None``) or without tqdm (a core install)."""
    try:
        from tqdm import tqdm
    except ImportError:
        return _NoBar()
    return tqdm(total=total, desc=desc, unit=unit, file=sys.stderr,
                disable=True if quiet else None, dynamic_ncols=True)
