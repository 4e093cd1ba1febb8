"""Elevation models: the ground height (metres above mean sea level) under WGS84 points.

A mission over hilly ground flies its ``ground`` tasks at a height above the terrain and keeps its safety margin
above it; both need the ground height at any point, which this module reads from a digital elevation model (DEM):

* SRTM ``.hgt`` tiles, read without any library: a square grid of big-endian int16 samples (1201 x 1201 at
  3 arc-seconds or 3601 x 3601 at 1 arc-second) whose file name gives the south-west corner (``N42E013.hgt``:
  latitude 42..43 N, longitude 13..14 E); row 0 is the northern edge, samples are grid nodes (the edges included);
* GeoTIFF files (EPSG:4326, north up), read with rasterio when the optional extra ``flyaq[terrain]`` is installed.

The heights between samples are bilinear, vectorised over numpy arrays. A point outside the model is an error
naming the point: a plan never silently assumes flat ground where the model stops.

A DEM file is untrusted input like the mission that names it: its size must be one the format allows (read with a
bound, never the whole of an arbitrary file), every sample must be a plausible height, and void samples (SRTM's
-32768, a GeoTIFF's nodata) are refused naming the first one's position: flyaq does not guess the ground under a
void (fill the voids with a GIS tool first).

>>> import numpy as np
>>> dem = ElevationModel(np.array([[10.0, 20.0], [0.0, 10.0]]), west=13.0, south=42.0, east=13.001, north=42.001)
>>> [round(float(h), 6) for h in dem.ground([13.0, 13.0005, 13.001], [42.0, 42.0005, 42.001])]
[0.0, 10.0, 20.0]
>>> dem.ground([13.002], [42.0])  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
flyaq.errors.FlyaqError: elevation model 'memory': the point (lon 13.002000, lat 42.000000) is outside its extent...
>>> parse_hgt_name("S01W072.hgt")
(-72, -1)
"""

from __future__ import annotations

import re
import weakref
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import FlyaqError

__all__ = ["ElevationModel", "HGT_SIZES", "HGT_VOID", "MIN_HEIGHT", "MAX_HEIGHT", "MAX_SAMPLES", "load_dem",
           "read_hgt", "read_geotiff", "parse_hgt_name", "hgt_bytes", "dem_path", "PLAN_TERRAIN_DIR",
           "mission_terrain", "copy_into_plan", "use_dem", "mission_folder",
           "plan_model_files", "plan_copy_name", "plan_terrain"]

#: samples per side an SRTM tile may have (3 and 1 arc-second tiles)
HGT_SIZES = (1201, 3601)
#: SRTM's marker of a sample without data
HGT_VOID = -32768
#: the plausible range of a ground height (m AMSL): the Dead Sea shore to above Everest
MIN_HEIGHT, MAX_HEIGHT = -500.0, 9000.0
#: the most samples a GeoTIFF may hold (a 1 arc-second tile's, times four): a bound on what one file may allocate
MAX_SAMPLES = 4 * 3601 * 3601
#: the folder of a plan that holds its copy of the mission's elevation model (the plan's mission.xmi names it)
PLAN_TERRAIN_DIR = "terrain"
_HGT_NAME = re.compile(r"^([NS])(\d{2})([EW])(\d{3})$", re.IGNORECASE)


@dataclass(frozen=True)
class ElevationModel:
    """Ground heights (m AMSL) on a regular longitude/latitude grid of nodes: ``heights[0, 0]`` is at
    (``west``, ``north``), ``heights[-1, -1]`` at (``east``, ``south``). ``source`` names it in errors."""

    heights: np.ndarray
    west: float
    south: float
    east: float
    north: float
    source: str = "memory"

    def __post_init__(self):
        h = np.asarray(self.heights, float)
        if h.ndim != 2 or h.shape[0] < 2 or h.shape[1] < 2:
            raise FlyaqError(f"elevation model '{self.source}': needs a grid of at least 2 x 2 samples")
        if not (self.west < self.east and self.south < self.north):
            raise FlyaqError(f"elevation model '{self.source}': empty extent")
        object.__setattr__(self, "heights", h)

    @property
    def extent(self) -> tuple:
        """``(west, south, east, north)`` in degrees: where :meth:`ground` answers."""
        return (self.west, self.south, self.east, self.north)

    def ground(self, lon, lat) -> np.ndarray:
        """The bilinear ground height (m AMSL) at the points ``lon``, ``lat`` (degrees, arrays of one shape);
        FlyaqError naming the first point outside the extent."""
        lon, lat = np.asarray(lon, float), np.asarray(lat, float)
        eps = 1e-9  # degrees (~0.1 mm): a point on the edge, computed by a frame round trip, is inside
        outside = ~((lon >= self.west - eps) & (lon <= self.east + eps) & (lat >= self.south - eps)
                    & (lat <= self.north + eps))
        if outside.any():
            k = int(np.flatnonzero(outside.ravel())[0])
            x, y = float(lon.ravel()[k]), float(lat.ravel()[k])
            raise FlyaqError(f"elevation model '{self.source}': the point (lon {x:.6f}, lat {y:.6f}) is outside its "
                             f"extent (lon {self.west:.6f}..{self.east:.6f}, lat {self.south:.6f}..{self.north:.6f})")
        rows, cols = self.heights.shape
        r = np.clip((self.north - lat) / (self.north - self.south) * (rows - 1), 0.0, rows - 1)
        c = np.clip((lon - self.west) / (self.east - self.west) * (cols - 1), 0.0, cols - 1)
        r0 = np.minimum(np.floor(r).astype(int), rows - 2)
        c0 = np.minimum(np.floor(c).astype(int), cols - 2)
        fr, fc = r - r0, c - c0
        h = self.heights
        top = h[r0, c0] * (1.0 - fc) + h[r0, c0 + 1] * fc
        bottom = h[r0 + 1, c0] * (1.0 - fc) + h[r0 + 1, c0 + 1] * fc
        return top * (1.0 - fr) + bottom * fr

    def spacing_deg(self) -> tuple:
        """``(dlon, dlat)``: the grid's sample spacing in degrees (what a sampling along a path must not exceed)."""
        rows, cols = self.heights.shape
        return ((self.east - self.west) / (cols - 1), (self.north - self.south) / (rows - 1))


def parse_hgt_name(name) -> tuple:
    """``(west, south)`` in whole degrees from an SRTM tile's file name (``N42E013.hgt`` -> ``(13, 42)``)."""
    m = _HGT_NAME.match(Path(name).stem)
    if m is None:
        raise FlyaqError(f"elevation model '{name}': an .hgt file must be named after its south-west corner, "
                         f"like N42E013.hgt")
    lat = int(m.group(2)) * (1 if m.group(1).upper() == "N" else -1)
    lon = int(m.group(4)) * (1 if m.group(3).upper() == "E" else -1)
    if abs(lat) > 89 or abs(lon) > 179:
        raise FlyaqError(f"elevation model '{name}': no such tile")
    return lon, lat


def _checked(heights, void, source, west, north, dlon, dlat) -> np.ndarray:
    """``heights`` as floats once no sample is void (``void``: the marker, or None) or implausible; FlyaqError
    naming the first bad sample's position."""
    bad = ~np.isfinite(heights) | (heights < MIN_HEIGHT) | (heights > MAX_HEIGHT)
    if void is not None:
        bad |= heights == void
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0])
        what = "a void" if void is not None and heights[i, j] == void else f"height {float(heights[i, j]):g} m"
        raise FlyaqError(f"elevation model '{source}': {what} at (lon {west + j * dlon:.6f}, lat "
                         f"{north - i * dlat:.6f}); flyaq does not guess the ground there (fill the voids first)")
    return heights.astype(float)


def read_hgt(path) -> ElevationModel:
    """An SRTM ``.hgt`` tile (no library needed); FlyaqError for a size or a name the format does not allow, a
    void or an implausible sample."""
    path = Path(path)
    west, south = parse_hgt_name(path.name)
    try:
        size = path.stat().st_size
        n = next((k for k in HGT_SIZES if 2 * k * k == size), None)
        if n is None:
            raise FlyaqError(f"elevation model '{path.name}': {size} bytes is not an SRTM tile "
                             f"({' or '.join(f'{2 * k * k}' for k in HGT_SIZES)} bytes)")
        with open(path, "rb") as fh:
            data = fh.read(2 * n * n)  # bounded: the size the format allows, even if the file grew meanwhile
    except OSError as exc:
        raise FlyaqError(f"elevation model '{path.name}': cannot read it ({exc.strerror or exc})") from None
    if len(data) != 2 * n * n:
        raise FlyaqError(f"elevation model '{path.name}': truncated while read")
    raw = np.frombuffer(data, dtype=">i2").reshape(n, n)
    step = 1.0 / (n - 1)
    heights = _checked(raw, HGT_VOID, path.name, west, south + 1, step, step)
    return ElevationModel(heights, float(west), float(south), float(west + 1), float(south + 1), path.name)


def read_geotiff(path) -> ElevationModel:
    """A GeoTIFF in EPSG:4326, north up, band 1 (needs the optional extra ``flyaq[terrain]``: rasterio); its pixel
    centres are the grid nodes. FlyaqError for another CRS, a rotated grid, too many samples or a nodata sample."""
    path = Path(path)
    try:
        import rasterio
    except ImportError:
        raise FlyaqError(f"elevation model '{path.name}': a GeoTIFF needs rasterio: pip install 'flyaq[terrain]' "
                         f"(or give an SRTM .hgt tile)") from None
    try:
        with rasterio.open(path) as src:
            crs = src.crs.to_epsg() if src.crs is not None else None
            if crs != 4326:
                raise FlyaqError(f"elevation model '{path.name}': its CRS is {src.crs or 'unset'}; flyaq reads "
                                 f"EPSG:4326 (WGS84 longitude/latitude) only")
            t = src.transform
            if t.b != 0.0 or t.d != 0.0 or t.a <= 0.0 or t.e >= 0.0:
                raise FlyaqError(f"elevation model '{path.name}': the grid must be north up, not rotated")
            if src.width * src.height > MAX_SAMPLES:
                raise FlyaqError(f"elevation model '{path.name}': {src.width} x {src.height} samples, more than "
                                 f"the {MAX_SAMPLES} flyaq reads; crop it to the mission's area")
            raw = src.read(1)
            nodata = src.nodata
    except FlyaqError:
        raise
    except Exception as exc:  # rasterio's errors for a file that is not a raster, or is damaged
        raise FlyaqError(f"elevation model '{path.name}': cannot read it ({str(exc).splitlines()[0]})") from None
    west, north = t.c + t.a / 2.0, t.f + t.e / 2.0
    rows, cols = raw.shape
    heights = _checked(raw.astype(float), nodata, path.name, west, north, t.a, -t.e)
    return ElevationModel(heights, west, north + (rows - 1) * t.e, west + (cols - 1) * t.a, north, path.name)


def load_dem(path) -> ElevationModel:
    """The elevation model in ``path``, by its suffix: ``.hgt`` (SRTM) or ``.tif``/``.tiff`` (GeoTIFF)."""
    suffix = Path(path).suffix.lower()
    if Path(path).exists() and not Path(path).is_file():  # a device or a pipe named like a DEM: never read
        raise FlyaqError(f"elevation model '{Path(path).name}': not a regular file")
    if suffix == ".hgt":
        return read_hgt(path)
    if suffix in (".tif", ".tiff"):
        return read_geotiff(path)
    raise FlyaqError(f"elevation model '{Path(path).name}': unknown format (an SRTM .hgt tile or a GeoTIFF .tif)")


def hgt_bytes(heights) -> bytes:
    """The bytes of an SRTM tile holding ``heights`` (a 1201 or 3601 square grid, row 0 north): how tests and
    examples write a synthetic DEM.

    >>> len(hgt_bytes(np.zeros((1201, 1201))))
    2884802
    """
    h = np.asarray(heights)
    if h.shape not in ((n, n) for n in HGT_SIZES):
        raise ValueError(f"an SRTM tile is {HGT_SIZES[0]} or {HGT_SIZES[1]} samples square, not {h.shape}")
    return np.round(h).astype(">i2").tobytes()


def mission_folder(mission) -> Path:
    """The folder of the file the mission was read from (the current folder for a mission built in memory): what
    its elevationModel is relative to."""
    resource = getattr(mission, "eResource", None)
    uri = getattr(getattr(resource, "uri", None), "plain", None)
    return Path(uri).parent if uri and "://" not in uri else Path.cwd()


def dem_path(mission, base_dir):
    """The file of the mission's elevation model (``Mission.elevationModel``, relative to ``base_dir``, the mission
    file's folder), or None when the mission names none: the ground is flat. The operator's ``--dem`` file
    (:func:`use_dem`) comes first.

    A mission arrives by mail: its own elevationModel may only name a file beside it, in its folder or below (no
    absolute path, no ``..``, no symbolic link leading out of the folder), so that a mission cannot make flyaq read
    (and copy into the plan folder) any file of the machine; FlyaqError in one line otherwise, pointing at
    ``--dem`` for a model kept elsewhere.

    >>> class M: elevationModel = "dem/N42E013.hgt"
    >>> dem_path(M(), "/missions").as_posix()
    '/missions/dem/N42E013.hgt'
    >>> M.elevationModel = "../N42E013.hgt"
    >>> dem_path(M(), "/missions")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    flyaq.errors.FlyaqError: the mission's elevationModel '../N42E013.hgt' must name a file in the mission's folder...
    """
    try:
        chosen = _OVERRIDES.get(mission)
    except TypeError:  # a stand-in that cannot be weakly referenced: never given --dem
        chosen = None
    if chosen is not None:
        return chosen
    name = getattr(mission, "elevationModel", None)
    if name is None or str(name).strip() == "":
        return None
    return _beside(str(name), Path(base_dir))


def _beside(name, base) -> Path:
    """``base``/``name`` when it stays inside ``base`` (see :func:`dem_path`)."""
    from pathlib import PurePosixPath, PureWindowsPath

    from .escaping import name_prefix

    posix, windows = PurePosixPath(name), PureWindowsPath(name)
    path = base / name
    outside = posix.is_absolute() or windows.is_absolute() or bool(windows.drive) or ".." in posix.parts \
        or ".." in windows.parts
    if not outside:
        try:
            path.resolve().relative_to(base.resolve())
        except (ValueError, OSError, RuntimeError):  # a link out of the folder, or a loop of links
            outside = True
    if outside:
        raise FlyaqError(f"the mission's elevationModel '{name_prefix(name)}' must name a file in the mission's "
                         f"folder or below it (no absolute path, no '..', no link out of it); give a model kept "
                         f"elsewhere with flyaq transform --dem FILE")
    return path


#: the operator's --dem file of a mission being transformed: mission -> absolute path (gone with the mission)
_OVERRIDES = weakref.WeakKeyDictionary()


def use_dem(mission, override):
    """The mission, its elevation model taken from the file ``override`` (``flyaq transform --dem``: the operator's
    choice, anywhere) in place of its own when given: validation, planning and the self-check then see one model.
    The mission's own elevationModel names that file too (its value is replaced when the plan's copy is made)."""
    if override is not None:
        path = Path(override).resolve()
        _OVERRIDES[mission] = path
        mission.elevationModel = str(path)
    return mission


def mission_terrain(mission, mission_dir):
    """``(file, ElevationModel)`` of the mission's model, or ``(None, None)`` when it names none."""
    path = dem_path(mission, mission_dir)
    return (path, load_dem(path)) if path is not None else (None, None)


def copy_into_plan(path, mission, folder) -> None:
    """The plan's own copy of the model file ``path`` (None: no model, nothing to do) in
    ``folder``/:data:`PLAN_TERRAIN_DIR`, and the mission (about to be written as the plan's ``mission.xmi``) naming
    that copy: a plan folder is checked on its own."""
    import shutil

    if path is None:
        return
    (Path(folder) / PLAN_TERRAIN_DIR).mkdir()
    shutil.copyfile(path, Path(folder) / PLAN_TERRAIN_DIR / plan_copy_name(path))
    mission.elevationModel = f"{PLAN_TERRAIN_DIR}/{plan_copy_name(path)}"


def plan_copy_name(path) -> str:
    """The name of the plan's copy of the model file ``path``: a tile keeps its SRTM name (it tells where the tile
    lies, and :func:`read_hgt` accepts only names of that pattern: letters N, S, E, W and digits); a GeoTIFF, whose
    name comes from the mission (untrusted) and says nothing, is ``elevation.tif``.

    >>> plan_copy_name("/dems/N42E013.hgt"), plan_copy_name("/dems/<b>'; x.tiff")
    ('N42E013.hgt', 'elevation.tif')
    """
    name = Path(path).name
    if Path(name).suffix.lower() == ".hgt" and _HGT_NAME.match(Path(name).stem):
        return name
    return "elevation.tif"


def plan_model_files(path) -> tuple:
    """The files of a plan the manifest hashes into its digest: the model files, and the plan's copy of the
    elevation model file ``path`` when there is one (another ground is another plan)."""
    from .planfolder import MODEL_FILES

    return MODEL_FILES if path is None else (*MODEL_FILES, f"{PLAN_TERRAIN_DIR}/{plan_copy_name(path)}")


def plan_terrain(folder):
    """The elevation model of the plan in ``folder`` (its ``terrain/`` copy, the one its manifest hashes into the
    digest), or None for a plan over flat ground: what ``flyaq simulate`` puts under its simulated vehicles."""
    from .planfolder import read_manifest

    manifest = read_manifest(folder) or {}
    names = [n for n in manifest.get("files", {}) if n.startswith(f"{PLAN_TERRAIN_DIR}/")]
    if not names:
        return None
    path = Path(folder) / names[0]
    if not path.is_file():
        raise FlyaqError(f"{folder}: its elevation model {names[0]} is not there (run flyaq transform again)")
    return load_dem(path)
