// A run's tags and note, edited in place (PATCH /api/runs/{id} {"tags", "note"}): tags as a
// comma-separated list, the note as free text. The server's error is shown at its field.
import { patch } from './api.js';
import { h, clear, toast } from './util.js';

export function runMetaEditor(run, onSaved = () => {}) {
  const tags = h('input', { type: 'text', id: 'run-tags', value: (run.tags || []).join(', '), placeholder: 'baseline, lab b', 'aria-label': 'Tags (comma-separated)' });
  const note = h('textarea', { id: 'run-note', rows: 3, maxlength: 4000, placeholder: 'what this run was for, what you saw', 'aria-label': 'Note' });
  note.value = run.note || '';
  const tagsErr = h('div.error', { role: 'alert' });
  const noteErr = h('div.error', { role: 'alert' });
  const status = h('span.muted.small', { 'aria-live': 'polite' });
  const save = h('button.btn.btn-sm', { type: 'button', id: 'run-meta-save', on: { click: submit } }, 'Save');
  const tagsField = h('label.field', { dataset: { field: 'tags' } }, h('span.small', 'Tags ', h('span.muted', 'comma-separated')), tags, tagsErr);
  const noteField = h('label.field', { dataset: { field: 'note' } }, h('span.small', 'Note'), note, noteErr);
  async function submit() {
    for (const [f, e] of [[tagsField, tagsErr], [noteField, noteErr]]) { f.classList.remove('invalid'); clear(e); }
    const body = { tags: tags.value.split(',').map((t) => t.trim()).filter(Boolean), note: note.value };
    save.disabled = true;
    try {
      const updated = await patch(`/api/runs/${encodeURIComponent(run.id)}`, body);
      status.textContent = 'saved';
      tags.value = (updated.tags || []).join(', ');
      onSaved(updated);
    } catch (e) {
      const at = e.field && e.field.startsWith('tags') ? [tagsField, tagsErr] : e.field === 'note' ? [noteField, noteErr] : null;
      if (at) { at[0].classList.add('invalid'); at[1].textContent = e.message; } else toast(`Saving tags and note failed: ${e.message}`, 'error');
      status.textContent = '';
    } finally { save.disabled = false; }
  }
  return h('section.panel', { id: 'run-meta' }, h('h2', 'Tags and note'), tagsField, noteField, h('div.row', save, status));
}
