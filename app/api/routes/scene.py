"""``/api/scene/{tab}``: the settings, view options and clock of one tab's 3D view.

The page pushes its parameters (the same nested SI body as every other
endpoint), the view options and the time controls here; the tab's scene
(:mod:`app.scene`) shows them at once by moving and recolouring its handles.
``GET`` reads the state back, ``GET .../nodes`` what the server holds for each
scene node, and ``DELETE .../connection`` closes the viewer's websocket (the
view reconnects by itself and the scene is built again). A ``GET`` creates
nothing: for a tab the server holds no session of (none pushed, no viewer
connected yet) it answers the state a new session would have, so reads
cannot fill the limit of open 3D views.
"""

from __future__ import annotations

from typing import Any, Literal

import anyio.from_thread
from fastapi import APIRouter, Path, Request
from pydantic import BaseModel, ConfigDict, Field, create_model

from ...scene import TAB_ID, SceneSession
from ...schemas import ModelParameters, parameter_dict
from ..deps import model_errors, params_from

router = APIRouter(prefix="/scene", tags=["scene"])

TabPath = Path(pattern=TAB_ID.pattern, description="Id of the browser tab (1 to 64 letters, digits, - or _).")
_STRICT = ConfigDict(strict=True, extra="forbid")


class SceneViewOptions(BaseModel):
    """What the wafer face shows."""

    model_config = _STRICT
    color_by: Literal["speed", "force"] | None = Field(
        None, description="Colour the wafer by the sliding speed |v_r| (eq. 1) or by the friction force "
                          "density p·h(|v_r|) (eq. 4); null: unchanged.")
    arrows: bool | None = Field(None, description="Show the friction-force directions; null: unchanged.")
    units: Literal["si", "eng"] | None = Field(
        None, description="Units of the wafer-face legend: SI (m/s, kPa) or the page's engineering units "
                          "(ft/min, psi); null: unchanged.")
    environment: bool | None = Field(
        None, description="Light the scene with a room's reflections (an environment map) and lamps "
                          "(true), or with lamps only (false: a third of the work of a frame where WebGL "
                          "runs in software); null: unchanged.")


class SceneTimeOptions(BaseModel):
    """The scene clock; a field left out is unchanged."""

    model_config = ConfigDict(extra="forbid")
    playing: bool | None = Field(None, description="Animate (true) or hold the scene time (false).")
    slow_motion: float | None = Field(None, ge=1e-4, le=10.0, allow_inf_nan=False,
                                      description="Scene seconds per wall-clock second [-].")
    t: float | None = Field(None, ge=0.0, le=1e6, allow_inf_nan=False,
                            description="Go to this scene time [s].")
    t_end: float | None = Field(None, gt=0.0, le=1e6, allow_inf_nan=False,
                                description="The animation loops over [0, t_end) [s] (the torque plot's time "
                                            "range); null: no loop.")
    update_rate: float | None = Field(None, ge=0.5, le=120.0, allow_inf_nan=False,
                                      description="Most scene updates per second the viewer wants (a page "
                                                  "that renders slowly asks for fewer) [1/s]; null: the "
                                                  "server's rate.")


SceneRequest = create_model(
    "SceneRequest", __base__=ModelParameters,
    __doc__="Model parameters (when any group is sent, the scene takes them, defaults for the rest), view "
            "options and time controls of one tab's 3D view.",
    view=(SceneViewOptions | None, Field(None, description="View options.")),
    time=(SceneTimeOptions | None, Field(None, description="Clock controls.")))


class SceneState(BaseModel):
    tab: str
    connected: bool = Field(description="Whether the tab's viewer is connected.")
    client_id: int | None = Field(description="viser's id of the connected viewer.")
    connects: int = Field(description="How many times a viewer of this tab has connected.")
    t: float = Field(description="Scene time now [s].")
    playing: bool
    slow_motion: float = Field(description="Scene seconds per wall-clock second [-].")
    t_end: float | None = Field(description="Loop length [s].")
    update_rate: float | None = Field(description="Most updates per second the viewer asked for [1/s].")
    tool_kind: str
    view: dict[str, Any]
    frames: int = Field(description="Scene updates sent to the viewer.")
    frame_rate: float = Field(description="Scene updates per second over the last ones [1/s].")
    frame_ms: float | None = Field(description="Mean server time to compute and queue one update [ms].")
    build_ms: float | None = Field(description="Time to build the scene for the viewer [ms].")
    visual_delay: float | None = Field(description="Travel time of a pad point from the conditioner disk "
                                                   "as drawn to the wafer center [s].")
    trail_window: float = Field(description="History of the conditioner trail drawn [s].")
    trail_cycles: int = Field(description="Belt cycles of conditioned bands drawn.")
    stick_point: tuple[float, float] | None = Field(description="Zero of |v_r| on the wafer, in the frame of "
                                                                "the relative motion [m].")
    relayed_frames: int = Field(0, description="viser frames the proxy has relayed to this tab's viewers.")


def _state(request: Request, session) -> dict[str, Any]:
    return {**session.state(), "relayed_frames": request.app.state.viser_proxy.relayed.get(session.tab, 0)}


@router.put("/{tab}", response_model=SceneState, summary="Push settings to a tab's 3D view")
def update_scene(request: Request, tab: str = TabPath, body: SceneRequest | None = None):
    """Set the parameters, view options and clock of the tab's scene; it shows them at once."""
    manager = request.app.state.scene
    params = params_from(body) if body is not None and parameter_dict(body) else None
    view = body.view.model_dump(exclude_none=True) if body is not None and body.view else None
    clock = None
    if body is not None and body.time is not None:
        clock = {k: getattr(body.time, k) for k in body.time.model_fields_set
                 if getattr(body.time, k) is not None or k in ("t_end", "update_rate")}
    with model_errors(body):
        session = manager.session(tab)
        session.update(params=params, view=view, time_=clock)
    return _state(request, session)


def _existing(request: Request, tab: str) -> SceneSession:
    """The tab's session, or (not stored) the default one a first push or viewer would create."""
    return request.app.state.scene.find(tab) or SceneSession(tab)


@router.get("/{tab}", response_model=SceneState, summary="State of a tab's 3D view")
def scene_state(request: Request, tab: str = TabPath):
    """The tab's settings, clock and frame counters; the defaults (not connected) for a tab without
    a session."""
    return _state(request, _existing(request, tab))


@router.get("/{tab}/nodes", summary="Scene nodes the server holds for a tab")
def scene_nodes(request: Request, tab: str = TabPath) -> dict[str, Any]:
    """For each node of the tab's scene: type, visibility, pose and digests of its geometry and colours
    (none for a tab with no session)."""
    session = _existing(request, tab)
    return {"tab": tab, "connected": session.connected, "nodes": session.nodes()}


@router.delete("/{tab}/connection", summary="Reset a tab's 3D-view connection")
def drop_connection(request: Request, tab: str = TabPath) -> dict[str, Any]:
    """Close the viewer websocket of the tab; the viewer reconnects and the scene is built again."""
    closed = anyio.from_thread.run(request.app.state.viser_proxy.drop, tab)
    return {"tab": tab, "closed": closed}
