"""Write config/foxglove/trms.json, the Foxglove layout of the live view and of the bags:
angles against their references, the voltages, the sliding variables, the diagnostics.

    .venv/bin/python tools/foxglove_layout.py        # rewrites the file

Built with foxglove-sdk's layout types from the topics' layouts (trms_common.layout, the
controller's state labels), so the paths cannot name a field the messages do not have;
test/test_live_view.py checks that the file is this script's output.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import foxglove.layouts as fl

from trms_common.layout import ANGLE_NAMES, ROTOR_NAMES
from trms_control.laws import Controller

OUT = Path(__file__).resolve().parents[1] / 'config' / 'foxglove' / 'trms.json'
STATE = ('stamp_s',) + Controller.STATE_LABELS      # /trms/controller/state's data, in order


def plot(title: str, series: list, ylabel: str) -> fl.PlotPanel:
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=[fl.PlotSeries(value=path, label=label) for path, label in series],
        y_axis_label=ylabel, show_legend=True, legend_display='top',
        time_window_mode='sliding', following_view_width=10.0))


def axis_panel(i: int, axis: str) -> fl.PlotPanel:
    return plot(f'{axis}: angle and reference', [
        (f'/trms/measurement.position[{i}]', f'{axis} (measured)'),
        (f'/trms/reference.points[0].positions[{i}]', f'{axis} reference'),
        (f'/trms/state/estimate.position[{i}]', f'{axis} (estimate)')], 'rad')


def layout() -> fl.Layout:
    angles = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(content=axis_panel(i, a)) for i, a in enumerate(ANGLE_NAMES)])
    voltages = plot('voltages', [(f'/trms/applied_command.effort[{i}]', f'{r} (applied)')
                                 for i, r in enumerate(ROTOR_NAMES)], 'V')
    sliding = plot('sliding variables', [
        (f'/trms/controller/state.data[{STATE.index(f"s_{a}")}]', f's {a}')
        for a in ANGLE_NAMES], '')
    parts = plot('equivalent and switching parts', [
        (f'/trms/controller/state.data[{STATE.index(f"{q}_{a}")}]', f'{q} {a}')
        for a in ANGLE_NAMES for q in ('u_eq', 'u_sw')], 'V')
    diagnostics = fl.DiagnosticsSummaryPanel(
        title='diagnostics', config=fl.DiagnosticsSummaryConfig(topic_to_render='/diagnostics'))
    right = fl.SplitContainer(direction='column', items=[
        fl.SplitItem(content=voltages), fl.SplitItem(content=sliding),
        fl.SplitItem(content=parts), fl.SplitItem(content=diagnostics)])
    return fl.Layout(content=fl.SplitContainer(direction='row', items=[
        fl.SplitItem(proportion=3, content=angles), fl.SplitItem(proportion=2, content=right)]))


def text() -> str:
    return json.dumps(json.loads(layout().to_json()), indent=2) + '\n'


if __name__ == '__main__':
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text())
    print(f'wrote {OUT}', file=sys.stderr)
