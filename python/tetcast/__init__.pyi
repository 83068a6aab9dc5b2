"""Type stubs of tetcast (direct volume rendering of tetrahedral meshes by ray casting)."""

import os
from typing import Any, Callable, Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

_Path = Union[str, "os.PathLike[str]"]
_Scene = Union[None, str, Mapping[str, Any]]
#: progress(image (H, W, 4) float32, round, last)
_Progress = Callable[[npt.NDArray[np.float32], int, bool], Any]
_Vec3 = Tuple[float, float, float]

#: The largest image side a scene may ask for (pixels).
MAX_IMAGE_SIDE: int
#: The field the default scene renders when a mesh has none (1 everywhere).
CONSTANT_FIELD: str

class Mesh:
    """A validated tetrahedral mesh with fields (given and returned in the caller's order)."""

    def __init__(self, points: npt.ArrayLike, tets: npt.ArrayLike) -> None:
        """``points`` (N, 3) float, ``tets`` (M, 4) integer 0-based vertex ids."""
    def add_point_field(self, name: str, values: npt.ArrayLike) -> None:
        """Add or replace a point field: (num_points,) or (num_points, k)."""
    def add_cell_field(self, name: str, values: npt.ArrayLike) -> None:
        """Add or replace a cell field: (num_cells,) or (num_cells, k)."""
    def set_field(self, name: str, values: npt.ArrayLike) -> None:
        """Replace an existing field's values (same association and components)."""
    def field(self, name: str, association: Optional[str] = None) -> npt.NDArray[np.float64]:
        """A field's values in the caller's order: (n,) or (n, k) float64."""
    @property
    def fields(self) -> List[Dict[str, Any]]:
        """Dicts with name, association, components, range."""
    @property
    def num_points(self) -> int:
        """Points the mesh was built from."""
    @property
    def num_cells(self) -> int:
        """Cells the mesh was built from."""
    @property
    def num_tets(self) -> int:
        """Tets after splitting the cells."""
    @property
    def bounds(self) -> Tuple[_Vec3, _Vec3]:
        """((xmin, ymin, zmin), (xmax, ymax, zmax))."""
    @property
    def report(self) -> Dict[str, Any]:
        """What validation found (counts of inverted, zero-volume, … tets; warnings)."""
    @property
    def time_step(self) -> Optional[Tuple[int, int, float]]:
        """(index, number of steps, time) for a file with time steps."""
    def default_scene(
        self,
        field: Optional[str] = None,
        size: Union[None, int, Tuple[int, int]] = None,
        view: Optional[str] = None,
        colormap: Optional[str] = None,
    ) -> Dict[str, Any]:
        """The default scene (what `tetcast scene` writes) as a dict; size: one int or (width, height)."""
    def scene(
        self,
        scene: _Scene = None,
        *,
        scalars: Optional[str] = None,
        cmap: Optional[str] = None,
        clim: Optional[Sequence[float]] = None,
        opacity: Union[None, str, float, Sequence[float]] = None,
        mode: Optional[str] = None,
        camera: Any = None,
        size: Union[None, int, Tuple[int, int]] = None,
        background: Union[None, str, Sequence[float]] = None,
        isovalue: Union[None, float, Sequence[float]] = None,
        shading: Union[None, bool, Mapping[str, Any]] = None,
        unit_distance: Optional[float] = None,
        view: Optional[str] = None,
        backend: Optional[str] = None,
    ) -> Dict[str, Any]:
        """The complete scene a render with these arguments renders (automatic < scene < keywords)."""
    @overload
    def render(
        self, scene: _Scene = None, outputs: None = None, progress: Optional[_Progress] = None,
        depth_in: Any = None,
        *,
        scalars: Optional[str] = None,
        cmap: Optional[str] = None,
        clim: Optional[Sequence[float]] = None,
        opacity: Union[None, str, float, Sequence[float]] = None,
        mode: Optional[str] = None,
        camera: Any = None,
        size: Union[None, int, Tuple[int, int]] = None,
        background: Union[None, str, Sequence[float]] = None,
        isovalue: Union[None, float, Sequence[float]] = None,
        shading: Union[None, bool, Mapping[str, Any]] = None,
        unit_distance: Optional[float] = None,
        view: Optional[str] = None,
        backend: Optional[str] = None,
    ) -> npt.NDArray[np.float32]: ...
    @overload
    def render(
        self, scene: _Scene, outputs: Iterable[str], progress: Optional[_Progress] = None, depth_in: Any = None,
        *,
        scalars: Optional[str] = None,
        cmap: Optional[str] = None,
        clim: Optional[Sequence[float]] = None,
        opacity: Union[None, str, float, Sequence[float]] = None,
        mode: Optional[str] = None,
        camera: Any = None,
        size: Union[None, int, Tuple[int, int]] = None,
        background: Union[None, str, Sequence[float]] = None,
        isovalue: Union[None, float, Sequence[float]] = None,
        shading: Union[None, bool, Mapping[str, Any]] = None,
        unit_distance: Optional[float] = None,
        view: Optional[str] = None,
        backend: Optional[str] = None,
    ) -> Dict[str, npt.NDArray[np.float32]]: ...
    @overload
    def render(
        self, scene: _Scene = None, *, outputs: Iterable[str], progress: Optional[_Progress] = None, depth_in: Any = None,
        scalars: Optional[str] = None,
        cmap: Optional[str] = None,
        clim: Optional[Sequence[float]] = None,
        opacity: Union[None, str, float, Sequence[float]] = None,
        mode: Optional[str] = None,
        camera: Any = None,
        size: Union[None, int, Tuple[int, int]] = None,
        background: Union[None, str, Sequence[float]] = None,
        isovalue: Union[None, float, Sequence[float]] = None,
        shading: Union[None, bool, Mapping[str, Any]] = None,
        unit_distance: Optional[float] = None,
        view: Optional[str] = None,
        backend: Optional[str] = None,
    ) -> Dict[str, npt.NDArray[np.float32]]: ...
    def png(self, scene: _Scene = None, **keywords: Any) -> bytes:
        """PNG bytes of a render (a complete or partial scene, the render keywords) over the scene's background."""
    @property
    def active_scalars(self) -> Optional[str]:
        """The field marked active (the default field), or None."""
    def set_active_scalars(self, name: Optional[str]) -> None:
        """Mark a field active (None clears the mark)."""
    def _repr_png_(self) -> bytes:
        """PNG bytes of the default scene (Jupyter)."""

def default_scene(
    mesh: Any,
    size: Union[int, Tuple[int, int]] = 512,
    field: Optional[str] = None,
    view: Optional[str] = None,
    colormap: Optional[str] = None,
) -> Dict[str, Any]:
    """The automatic scene of a Mesh, PyVista grid or mesh file; size: one int or (width, height)."""

def render(
    mesh: Any,
    scalars: Optional[str] = None,
    cmap: Optional[str] = None,
    clim: Optional[Sequence[float]] = None,
    opacity: Union[None, str, float, Sequence[float]] = None,
    mode: Optional[str] = None,
    camera: Any = None,
    size: Union[None, int, Tuple[int, int]] = None,
    background: Union[None, str, Sequence[float]] = None,
    isovalue: Union[None, float, Sequence[float]] = None,
    shading: Union[None, bool, Mapping[str, Any]] = None,
    scene: _Scene = None,
    *,
    unit_distance: Optional[float] = None,
    view: Optional[str] = None,
    backend: Optional[str] = None,
    outputs: Optional[Iterable[str]] = None,
    progress: Optional[_Progress] = None,
    depth_in: Any = None,
) -> Union[npt.NDArray[np.float32], Dict[str, npt.NDArray[np.float32]]]:
    """Render a Mesh, PyVista grid or mesh file with add_volume-like keywords over the automatic scene."""

def render_distributed(
    comm: Any, mesh: Optional[Mesh], scene: Union[str, Mapping[str, Any]], outputs: Optional[Iterable[str]] = None
) -> Union[None, npt.NDArray[np.float32], Dict[str, npt.NDArray[np.float32]]]:
    """Render a mesh spread over ranks (mpi4py or any communicator object); rank 0 gets the image."""

def read(path: _Path, time_step: Optional[int] = None) -> Mesh:
    """Read a mesh file (every format the command line reads)."""

def from_pyvista(grid: Any) -> Mesh:
    """A mesh of a pyvista.UnstructuredGrid (or vtkUnstructuredGrid) with its data arrays."""

def _from_arrays(
    points: npt.ArrayLike,
    celltypes: npt.ArrayLike,
    offsets: npt.ArrayLike,
    connectivity: npt.ArrayLike,
    point_fields: Optional[Mapping[str, npt.ArrayLike]] = None,
    cell_fields: Optional[Mapping[str, npt.ArrayLike]] = None,
) -> Mesh:
    """A mesh of a VTK 9 cell list (offsets one longer than celltypes)."""

def to_png(
    path: _Path, rgba: npt.ArrayLike, background: Sequence[float] = (0.0, 0.0, 0.0, 1.0)
) -> None:
    """Composite (H, W, 4) premultiplied RGBA over ``background`` and write the file."""

def encode_png(rgba: npt.ArrayLike, background: Sequence[float] = (0.0, 0.0, 0.0, 1.0)) -> bytes:
    """The PNG bytes to_png would write."""

def show(rgba: npt.ArrayLike, background: Sequence[float] = (0.32, 0.34, 0.43, 1.0)) -> None:
    """Show an image inline (IPython) or with matplotlib."""

def has_gpu() -> bool:
    """Whether this module was built with the GPU backend (backend="gpu")."""

def colormaps() -> List[str]:
    """The colour-map preset names."""
