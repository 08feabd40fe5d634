"""The Plan tab's Save run / Open run and the convergence downloads (CSV, PNG chart), also on the Compare tab.

Built like the Map tab's Upload and Download (:mod:`app.web.panels`): every
callback goes through :func:`~app.web.panels.guarded`, so a refusal is one red
notification for the browser that acted and changes nothing; uploads pass
:mod:`app.web.hardening`'s guard (size, count) before viser buffers them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import viser

from app.web.widgets import Context, guarded, notify_client
from planner.runfile import MAX_RUN_BYTES


@dataclass
class ExportButtons:
    gui_csv: viser.GuiButtonHandle
    gui_png: viser.GuiButtonHandle


@dataclass
class RunFilesPanel:
    gui_save: viser.GuiButtonHandle
    gui_open: viser.GuiUploadButtonHandle
    exports: ExportButtons


def build_export_buttons(gui: viser.GuiApi, ctx: Context) -> ExportButtons:
    """Download CSV and Download PNG chart of the last finished run or Compare."""
    gui_csv = gui.add_button(
        "Download CSV",
        icon=viser.Icon.TABLE,
        hint="per iteration: best so far, iteration best, mean, ants at E (per algorithm for a Compare)",
    )
    gui_png = gui.add_button(
        "Download PNG chart",
        icon=viser.Icon.CHART_LINE,
        hint="the convergence chart, drawn like uav-aco bench's figures",
    )

    def download(kind: str) -> Any:
        def send(event: Any) -> None:
            name, data = ctx.shown().convergence_file(kind)
            event.client.send_file_download(name, data, save_immediately=True)

        return send

    gui_csv.on_click(guarded("Download CSV", download("csv")))
    gui_png.on_click(guarded("Download PNG chart", download("png")))
    return ExportButtons(gui_csv, gui_png)


def build_run_files_panel(gui: viser.GuiApi, ctx: Context) -> RunFilesPanel:
    """A folder with Save run, Open run and the two convergence downloads."""
    with gui.add_folder("Save, open and export", expand_by_default=False):
        gui_save = gui.add_button(
            "Save run",
            icon=viser.Icon.DEVICE_FLOPPY,
            hint="one JSON file: map, rule, algorithm, every parameter, seed and result "
            "(uav-aco plan --run replays it)",
        )
        gui_open = gui.add_upload_button(
            "Open run",
            icon=viser.Icon.FOLDER_OPEN,
            hint=f"a run file (Save run, or uav-aco plan --save-run), up to "
            f"{MAX_RUN_BYTES // 1024**2} MiB: restores its map, algorithm, "
            "parameters and seed; Run then replays it",
        )
        exports = build_export_buttons(gui, ctx)

    def save(event: Any) -> None:
        name, data = ctx.shown().save_run()
        event.client.send_file_download(name, data, save_immediately=True)

    def open_run(event: Any) -> None:
        f = event.target.value
        name = f.name if isinstance(f.name, str) else "run"
        content = f.content if isinstance(f.content, bytes) else b""
        message = ctx.act().open_run(name, content)
        notify_client(event.client, "Run opened", message, error=False)

    gui_save.on_click(guarded("Save run", save))
    gui_open.on_upload(guarded("Open run refused", open_run))
    return RunFilesPanel(gui_save, gui_open, exports)
