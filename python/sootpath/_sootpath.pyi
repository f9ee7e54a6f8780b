"""The native module; scripts use the functions of `sootpath` instead."""

from typing import Any, List, Optional, Sequence, Tuple

import numpy as np

VERSION: str

class SootpathError(Exception): ...

def to_toml_text(d: dict) -> str: ...
def set_args(set: Optional[Any] = None) -> List[str]: ...
def run(
    case_path: Optional[str],
    case_text: Optional[str],
    set: Sequence[str],
    out: str,
    threads: Optional[int] = None,
    force: bool = False,
    progress: bool = False,
) -> Tuple[List[str], List[str]]: ...
def turbulence(case_path: Optional[str], case_text: Optional[str], set: Sequence[str]) -> str: ...
def sweep(
    path: str,
    out: str,
    set: Sequence[str],
    replicates: Optional[int] = None,
    threads: Optional[int] = None,
    force: bool = False,
    progress: bool = False,
) -> List[str]: ...
def story(dir: str, particle: Optional[int], prefix: str) -> Tuple[str, int]: ...
def read_table(path: str) -> Tuple[List[str], List[np.ndarray]]: ...
