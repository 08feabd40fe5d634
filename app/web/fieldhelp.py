"""A few lines of script in the page that say when a number field did not take a key.

viser 1.1's number field (Mantine's ``NumberInput``) silently drops every key
that cannot be part of its number: letters, an ``e`` (so ``1e30`` becomes
``130``), a ``.`` in a whole-number field (``12.5`` becomes ``125``). A field
whose text was selected is left blank, and the browser sends nothing at all
when its text is no number, so the server cannot know. This script, added
once to each page by :func:`add_field_help`, watches the page's number fields:

* a printable key the field did not take shows a red line under the field,
  naming the key and what the field takes (whole numbers, or numbers);
* a field left blank is given its value back when it loses the focus (through
  the input event React listens to, so the page's state and the field agree),
  with a line saying that value is still the one in force.

It adds no control and sends nothing of its own; the server-side checks
(:mod:`app.web.hardening`, :func:`app.web.panels.bind`) are unchanged.
viser's HTML element inserts its content as HTML, and an image that fails to
load (an empty ``data:`` URL, so no request leaves the page) runs its
``onerror`` handler: the one way viser's public API offers to run a script.
"""

from __future__ import annotations

import viser

_SCRIPT = r"""
if (!window.__uavFieldHelp) {
  window.__uavFieldHelp = true;
  const numeric = (el) => el instanceof HTMLInputElement && (el.inputMode === 'decimal' || el.inputMode === 'numeric');
  const labelOf = (el) => {
    const root = el.closest('[id]');
    const id = el.id || (root && root.id);
    const label = id && document.querySelector(`label[for="${id}"]`);
    return label ? label.textContent.trim() : 'This field';
  };
  const say = (el, text) => {
    const old = document.getElementById('uav-field-help');
    if (old) old.remove();
    const r = el.getBoundingClientRect();
    const note = document.createElement('div');
    note.id = 'uav-field-help';
    note.setAttribute('role', 'status');
    note.textContent = text;
    note.style.cssText = `position:fixed;left:${Math.max(4, r.right - 300)}px;top:${r.bottom + 2}px;width:296px;` +
      'z-index:10000;background:#fff4f4;color:#b00020;border:1px solid #b00020;border-radius:4px;' +
      'padding:3px 6px;font:12px sans-serif;pointer-events:none';
    document.body.appendChild(note);
    clearTimeout(window.__uavFieldHelpTimer);
    window.__uavFieldHelpTimer = setTimeout(() => note.remove(), 5000);
  };
  const held = new WeakMap();
  document.addEventListener('focusin', (e) => { if (numeric(e.target)) held.set(e.target, e.target.value); });
  document.addEventListener('keydown', (e) => {
    const el = e.target;
    if (!numeric(el) || e.key.length !== 1 || e.ctrlKey || e.metaKey || e.altKey) return;
    const before = el.value;
    setTimeout(() => {
      if (el.value.includes(e.key) && el.value.length > before.length) { held.set(el, el.value || held.get(el)); return; }
      if (/[0-9]/.test(e.key)) return;
      const what = e.key === '.' || e.key === ',' ? 'whole numbers only' : 'numbers only (digits, "." and "-")';
      say(el, `${labelOf(el)}: ${what}; "${e.key}" was not taken. The field shows the value typed so far.`);
    }, 0);
  });
  document.addEventListener('focusout', (e) => {
    const el = e.target;
    if (!numeric(el) || el.value !== '' || !held.get(el)) return;
    const value = held.get(el);
    Object.getOwnPropertyDescriptor(HTMLInputElement.prototype, 'value').set.call(el, value);
    el.dispatchEvent(new Event('input', { bubbles: true }));
    say(el, `${labelOf(el)}: an empty field is no number; the value in force stays ${value}.`);
  });
}
"""


def add_field_help(gui: viser.GuiApi) -> None:
    """Add the script (an invisible HTML element) to one browser's panel."""
    script = " ".join(line.strip() for line in _SCRIPT.strip().splitlines())
    gui.add_html(f'<img src="data:," alt="" style="display:none" onerror="{_attribute(script)}">')


def _attribute(text: str) -> str:
    """``text`` inside a double-quoted HTML attribute."""
    return text.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;").replace(">", "&gt;")
