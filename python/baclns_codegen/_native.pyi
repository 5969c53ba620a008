"""Type stubs of ``baclns_codegen._native`` (re-exported by ``baclns_codegen``)."""

from os import PathLike
from typing import Any, Dict, List, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

_Path = Union[str, "PathLike[str]"]
_Floats = Union[float, Sequence[float], npt.NDArray[np.float64]]
_States = Union[Sequence[float], Sequence[Sequence[float]], npt.NDArray[np.float64]]
_Vectors = Union[Sequence[float], Sequence[Sequence[float]], npt.NDArray[np.float64]]

__all__ = [
    "DatasetReport",
    "Law",
    "Simulation",
    "SimulationError",
    "System",
    "SystemFileError",
    "TARGETS",
    "__version__",
    "dataset",
    "load",
    "loads",
    "run_cli",
    "simulate",
]
__version__: str
#: The code generation targets: "c", "rust", "python", "matlab", "ros2".
TARGETS: List[str]

class SystemFileError(ValueError):
    """A system file that breaks a rule of the format, or that has no backstepping law.

    ``str(e)`` is the command line's message (after ``error: ``).
    """

    #: The file as named (``<string>`` for ``loads`` without a name).
    file: str
    #: The dotted TOML key (``dynamics.omega``), or None.
    key: Optional[str]
    #: The 1-based line of the key (or of a TOML syntax error) in the file, or None.
    line: Optional[int]
    #: For expressions, the 1-based column inside the key's string, or None.
    column: Optional[int]

class SimulationError(RuntimeError):
    """A simulation that could not be completed (divergence, a law that is not finite, a
    setting out of range)."""

    #: The run up to where it stopped, or None.
    partial: Optional["Simulation"]

@final
class System:
    """A system file, read and validated (not yet derived)."""

    @property
    def file(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def description(self) -> Optional[str]: ...
    @property
    def states(self) -> List[str]: ...
    @property
    def input(self) -> str: ...
    @property
    def parameters(self) -> Dict[str, float]: ...
    @property
    def gains(self) -> Dict[str, float]: ...
    @property
    def method(self) -> str: ...
    def derive(self, method: Optional[str] = None) -> "Law":
        """Derive and certify the law ("backstepping", "baclns" or "adaptive"; default:
        the file's)."""

@final
class Law:
    """A derived and certified control law with its lowered programs."""

    @property
    def law(self) -> Optional[str]:
        """``u = ...`` (the ``law`` field of ``law --format json``)."""
    @property
    def name(self) -> str: ...
    @property
    def method(self) -> str: ...
    @property
    def states(self) -> List[str]: ...
    @property
    def input(self) -> str: ...
    @property
    def chain(self) -> List[str]: ...
    @property
    def errors(self) -> List[Optional[str]]: ...
    @property
    def virtual_controls(self) -> List[Optional[str]]: ...
    @property
    def lyapunov(self) -> Optional[str]: ...
    @property
    def lyapunov_derivative(self) -> Optional[str]: ...
    @property
    def certificate(self) -> Dict[str, Any]: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def reference(self) -> str: ...
    @property
    def unknown(self) -> Optional[List[str]]:
        """The unknown parameters of an adaptive law, or None."""
    @property
    def estimates(self) -> Optional[List[str]]:
        """The estimates' names (the order of ``theta_hat``), or None."""
    @property
    def adaptation_gains(self) -> Optional[Dict[str, float]]: ...
    @property
    def update_law(self) -> Optional[Dict[str, str]]:
        """Estimate name -> its time derivative, or None."""
    @property
    def parameters(self) -> Dict[str, float]: ...
    @property
    def gains(self) -> Dict[str, float]: ...
    @property
    def latex(self) -> str: ...
    @property
    def text(self) -> str: ...
    @property
    def n(self) -> int: ...
    @property
    def external_reference(self) -> bool: ...
    @property
    def input_limits(self) -> Optional[Tuple[float, float]]: ...
    @property
    def lowering(self) -> str: ...
    def to_dict(self) -> Dict[str, Any]:
        """The ``law --format json`` object."""
    def to_sympy(self) -> Dict[str, Any]:
        """The expressions as SymPy objects (needs SymPy)."""
    def control(
        self,
        x: _States,
        t: Optional[_Floats] = 0.0,
        yr: Optional[_Vectors] = None,
        theta_hat: Optional[_Vectors] = None,
    ) -> Union[float, npt.NDArray[np.float64]]:
        """u(t, x): a float for x of shape (n,), an array (m,) for x of shape (m, n).

        ``yr`` (external reference) and ``theta_hat`` (adaptive laws) are required exactly
        when the law reads them: shape (k,) for every row, or (m, k)."""
    def adapt(
        self,
        x: _States,
        theta_hat: _Vectors,
        t: Optional[_Floats] = 0.0,
        yr: Optional[_Vectors] = None,
    ) -> npt.NDArray[np.float64]:
        """The update law d(theta_hat)/dt of an adaptive law: shape (P,) or (m, P)."""
    def dynamics(
        self, x: _States, u: _Floats, t: Optional[_Floats] = 0.0
    ) -> npt.NDArray[np.float64]:
        """dx/dt = f(t, x, u) with the nominal parameters: shape (n,) or (m, n)."""
    def generate(
        self,
        target: str,
        float: str = "f64",
        no_std: bool = False,
        lowering: Optional[str] = None,
        single_file: bool = False,
        templates: Optional[_Path] = None,
    ) -> Dict[str, str]:
        """File name -> source, as ``--target TARGET -o DIR`` writes them."""
    def write(
        self,
        target: str,
        out_dir: _Path,
        float: str = "f64",
        no_std: bool = False,
        lowering: Optional[str] = None,
        templates: Optional[_Path] = None,
    ) -> List[str]:
        """Write the files into ``out_dir`` (only those that changed); their paths."""

@final
class Simulation:
    """A simulated run."""

    @property
    def t(self) -> npt.NDArray[np.float64]: ...
    @property
    def x(self) -> npt.NDArray[np.float64]: ...
    @property
    def u(self) -> npt.NDArray[np.float64]: ...
    @property
    def z(self) -> npt.NDArray[np.float64]: ...
    @property
    def V(self) -> npt.NDArray[np.float64]: ...
    @property
    def reference(self) -> npt.NDArray[np.float64]: ...
    @property
    def theta_hat(self) -> Optional[npt.NDArray[np.float64]]:
        """The estimates of an adaptive law, shape (m, P) (the last columns of x)."""
    @property
    def states(self) -> List[str]: ...
    @property
    def name(self) -> str: ...
    @property
    def input(self) -> str: ...
    @property
    def law(self) -> str: ...
    @property
    def metrics(self) -> Dict[str, Any]: ...
    @property
    def table(self) -> str: ...
    @property
    def notes(self) -> List[str]: ...
    def csv(self) -> str: ...
    def to_csv(self, path: _Path) -> None: ...
    def plot(self) -> Any:
        """A matplotlib figure of the run (needs matplotlib)."""
    def __len__(self) -> int: ...

@final
class DatasetReport:
    """What ``dataset`` wrote; ``str(report)`` is what the ``dataset`` command prints."""

    @property
    def parts(self) -> List[Dict[str, Any]]:
        """One dict per part: ``file``, ``ids`` (start, end), ``rows``, ``rejected``
        (kind -> count) and ``examples`` (``id``, ``kind``, ``message``)."""
    @property
    def manifest(self) -> Optional[str]:
        """``output/manifest.json``, or None while parts of other shards are missing."""
    @property
    def missing(self) -> List[int]: ...
    @property
    def rows(self) -> int: ...
    @property
    def rejected(self) -> Dict[str, int]: ...

def load(path: _Path) -> System:
    """Read and validate a system file."""

def loads(text: str, file: Optional[_Path] = None) -> System:
    """Validate a system file's text; ``file`` names it in messages."""

def simulate(
    system: Union[System, Law, _Path],
    *,
    method: Optional[str] = None,
    lowering: Optional[str] = None,
    open_loop: bool = False,
    t_final: Optional[float] = None,
    dt: Optional[float] = None,
    integrator: Optional[str] = None,
    rtol: Optional[float] = None,
    atol: Optional[float] = None,
    initial_state: Optional[Sequence[float]] = None,
    initial_estimate: Optional[Sequence[float]] = None,
    sample_period: Optional[float] = None,
    output_every: Optional[int] = None,
    plant_parameters: Optional[Dict[str, float]] = None,
) -> Simulation:
    """Run the closed loop; keywords override the file's ``[simulation]`` table."""

def dataset(
    family: _Path,
    count: int,
    seed: int,
    output: _Path,
    *,
    shard: Optional[Tuple[int, int]] = None,
    shards: Optional[int] = None,
    timings: bool = False,
) -> DatasetReport:
    """Write certified rows drawn from a family file as Parquet parts and a manifest."""

def run_cli(argv: List[str]) -> int: ...
