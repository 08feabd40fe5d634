"""One browser's input on the map: a click on a column, and a box dragged with a paint tool.

A click goes to the session's click tool (:meth:`app.session.controller.Controller.apply_tool`), or, with
the Inspect tool, to the browser's :class:`~app.web.explain_view.ExplainView` (read-only, so it works while
following too). A dragged box paints every column whose drawn top centre it covers, projected through the
camera this browser reported (:mod:`app.session.maptools`), on the map this browser shows. A refusal or a
note becomes a notification for this browser alone; nothing a browser sends can raise out of here.
"""

from __future__ import annotations

import logging
from typing import Any, Protocol

import numpy as np
import viser

from app.session.controller import PAINT_TOOLS, Controller, Refused
from app.session.maptools import CameraView, RectPainter, cells_in_rect, screen_rect
from app.web.explain_view import ExplainView
from app.web.scene import MapScene, instance_transforms
from app.web.widgets import notify_client

__all__ = ["MapInput"]

log = logging.getLogger("uav-aco.app")


class InputContext(Protocol):
    """What the input acts on: one browser's view."""

    client: viser.ClientHandle
    explain: ExplainView
    scene: MapScene

    def act(self) -> Controller: ...

    def shown(self) -> Controller: ...


class MapInput:
    """The clicks and dragged boxes of one browser.

    Args:
        ctx: the browser's view (its client, scene and explain view; the sessions it acts on and shows).
    """

    def __init__(self, ctx: InputContext) -> None:
        self.ctx = ctx
        self.painter = RectPainter(ctx.client.scene, self.on_rect)
        """Registers the box gesture while a paint tool is chosen (:meth:`RectPainter.enable`)."""

    def _mine(self, client: viser.ClientHandle | None) -> bool:
        return client is None or client.client_id == self.ctx.client.client_id

    def on_cell_click(self, client: viser.ClientHandle | None, cell: tuple[int, int]) -> None:
        """A click on column ``cell`` (from :class:`~app.web.scene.MapScene`'s ray pick)."""
        if not self._mine(client):
            return
        ctx = self.ctx
        tool = ""
        try:
            tool = ctx.shown().view().tool
            if tool == "inspect":  # read-only: allowed while following, too
                ctx.explain.inspect(cell)
                return
            note = ctx.act().apply_tool(cell)
        except Refused as exc:
            notify_client(ctx.client, "Agent refused" if tool == "agent" else "Edit refused", str(exc))
        except Exception as exc:  # noqa: BLE001 - a click must never kill the server
            log.exception("click on %s failed", cell)
            notify_client(ctx.client, "Edit failed", f"internal error: {type(exc).__name__}")
        else:
            if note:
                notify_client(ctx.client, "Painted", note, error=False)

    def on_rect(self, client: viser.ClientHandle | None, corner_a: Any, corner_b: Any) -> None:
        """A box dragged with a paint tool: fill or clear every column whose drawn top centre it covers
        (app/session/maptools.py), through this browser's camera, on the map this browser shows."""
        if not self._mine(client):
            return
        ctx = self.ctx
        try:
            lo, hi = screen_rect(corner_a, corner_b)
            ctrl = ctx.act()
            tool, grid = ctrl.view().tool, ctx.scene.grid
            if tool not in PAINT_TOOLS or grid is None:
                raise Refused("choose a paint tool (Click tool) to paint a box")
            positions, scales = instance_transforms(grid)
            tops = positions.astype(np.float64)
            tops[:, 2] = scales[:, 2]
            mask = cells_in_rect(tops, CameraView.of(ctx.client.camera), lo, hi).reshape(grid.rows, grid.cols)
            note = ctrl.paint(mask, fill=tool == "fill", shape=(grid.rows, grid.cols))
        except Refused as exc:
            notify_client(ctx.client, "Paint refused", str(exc))
        except Exception as exc:  # noqa: BLE001 - a gesture must never kill the server
            log.exception("painting a box failed")
            notify_client(ctx.client, "Paint failed", f"internal error: {type(exc).__name__}")
        else:
            if note:
                notify_client(ctx.client, "Painted", note, error=False)
