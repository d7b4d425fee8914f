// report.html's image viewer: plain JS, no network. Images are only shown, never read back (a canvas would be
// tainted by file:// images); exposure is an SVG filter that scales linear RGB.
(() => {
  'use strict';
  const DATA = JSON.parse(document.getElementById('audit-data').textContent);
  const SLOTS = ['reference', 'pt', 'pt+oidn', 'ic', 'ic+oidn', 'diff', 'flip'];
  const LABEL = { reference: 'Reference', diff: '×16 diff', flip: 'ꟻLIP' };
  for (const [m, l] of DATA.methods) LABEL[m] = l;
  const SVGNS = 'http://www.w3.org/2000/svg';
  const viewers = [];
  let active = null;

  function el(tag, attrs = {}, ...kids) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs)) {
      if (k === 'class') e.className = v;
      else if (k === 'text') e.textContent = v;
      else e.setAttribute(k, v);
    }
    for (const k of kids) e.append(k);
    return e;
  }
  const fmt = (x, d) => (typeof x === 'number' && isFinite(x) ? x.toFixed(d) : '—');
  const isMethod = (s) => s !== 'reference' && s !== 'diff' && s !== 'flip';

  class Viewer {
    constructor(root, sc, index) {
      this.root = root;
      this.sc = sc;
      this.index = index;
      this.runFor = {};
      for (const [m] of DATA.methods) if (sc.equalTime[m] !== undefined) this.runFor[m] = sc.equalTime[m];
      this.last = ['ic', 'pt', 'pt+oidn', 'ic+oidn'].find((m) => m in this.runFor) || null;
      this.a = ['ic', 'pt', 'pt+oidn', 'ic+oidn', 'reference'].find((s) => this.resolve(s)) || 'reference';
      this.b = this.resolve('reference') ? 'reference' : (['pt', 'ic'].find((s) => s !== this.a && this.resolve(s)) || this.a);
      this.mapKind = this.resolve('flip') ? 'flip' : 'diff';
      this.split = 0.5;
      this.ev = 0;
      this.view = { z: 1, x: 0, y: 0 };
      this.fitted = true;
      this.build();
      this.update();
      requestAnimationFrame(() => this.fit());
    }

    // what a slot shows now: { src, label, map, run } or null where this audit has no such image
    resolve(slot) {
      const sc = this.sc;
      if (slot === 'reference') return sc.reference ? { src: sc.reference, label: sc.referenceLabel, map: false, run: null } : null;
      const m = isMethod(slot) ? slot : this.last;
      const j = m ? this.runFor[m] : undefined;
      const r = j === undefined ? null : sc.runs[j];
      if (!r) return null;
      const name = `${r.label}, ${r.setting}`;
      if (slot === 'diff') return r.diff ? { src: r.diff, label: `×16 |${name} − reference|`, map: true, run: j } : null;
      if (slot === 'flip') return r.flipMap ? { src: r.flipMap, label: `ꟻLIP: ${name}`, map: true, run: j } : null;
      return r.img ? { src: r.img, label: name, map: false, run: j } : null;
    }

    build() {
      const sc = this.sc;
      const w = sc.width || 1;
      const h = sc.height || 1;
      // the exposure filter: the browser converts to linear RGB (color-interpolation-filters), scales, converts back
      const f = document.createElementNS(SVGNS, 'filter');
      f.id = `exposure-${this.index}`;
      f.setAttribute('color-interpolation-filters', 'linearRGB');
      const ct = document.createElementNS(SVGNS, 'feComponentTransfer');
      this.funcs = ['feFuncR', 'feFuncG', 'feFuncB'].map((n) => {
        const fn = document.createElementNS(SVGNS, n);
        fn.setAttribute('type', 'linear');
        fn.setAttribute('slope', '1');
        ct.append(fn);
        return fn;
      });
      f.append(ct);
      document.getElementById('filters').append(f);

      const slotButtons = (cls, title) => SLOTS.map((s, i) => {
        const b = el('button', { type: 'button', class: cls, 'data-slot': s, title: `${title}: ${LABEL[s]} (${cls === 'cmp' ? 'Shift+' : ''}${i + 1})` }, el('kbd', { text: String(i + 1) }), LABEL[s]);
        b.addEventListener('click', () => (cls === 'cmp' ? this.setB(s) : this.setA(s)));
        return b;
      });
      this.aButtons = slotButtons('img', 'Show');
      this.bButtons = slotButtons('cmp', 'Right of the split');
      this.splitInput = el('input', { type: 'range', class: 'split', min: '0', max: '100', step: '0.5', value: '50', 'aria-label': 'split position' });
      this.splitInput.addEventListener('input', () => this.setSplit(this.splitInput.value / 100));
      this.evInput = el('input', { type: 'range', class: 'exposure', min: '-8', max: '8', step: '0.25', value: '0', 'aria-label': 'exposure in stops' });
      this.evOut = el('output', { text: '±0 EV' });
      this.evInput.addEventListener('input', () => this.setExposure(Number(this.evInput.value)));
      const fitB = el('button', { type: 'button', class: 'fit', title: 'Fit the image to the pane (0)' }, el('kbd', { text: '0' }), 'fit');
      fitB.addEventListener('click', () => this.fit());
      this.mapButtons = ['diff', 'flip'].map((k) => {
        const b = el('button', { type: 'button', class: 'map', 'data-map': k, title: 'Right pane (M toggles)' }, LABEL[k]);
        b.addEventListener('click', () => this.setMap(k));
        return b;
      });

      const layer = (cls) => {
        const img = el('img', { alt: '', width: String(w), height: String(h), draggable: 'false' });
        img.addEventListener('load', () => {
          if (img.naturalWidth && (img.naturalWidth !== this.w || img.naturalHeight !== this.h) && !this.sc.width) {
            this.w = img.naturalWidth;
            this.h = img.naturalHeight;
            this.fit();
          }
        });
        const stage = el('div', { class: 'stage' }, img);
        return { root: el('div', { class: `layer ${cls}` }, stage), stage, img };
      };
      this.w = w;
      this.h = h;
      this.la = layer('a');
      this.lb = layer('b');
      this.lm = layer('m');
      this.splitLine = el('div', { class: 'splitline' });
      this.labelL = el('div', { class: 'label l' });
      this.labelR = el('div', { class: 'label r' });
      this.labelM = el('div', { class: 'label l' });
      this.main = el('div', { class: 'pane main', title: 'wheel: zoom · drag: pan · double-click: fit' }, this.la.root, this.lb.root, this.splitLine, this.labelL, this.labelR);
      this.mapPane = el('div', { class: 'pane map', title: 'wheel: zoom · drag: pan · double-click: fit' }, this.lm.root, this.labelM);
      for (const p of [this.main, this.mapPane]) {
        p.style.aspectRatio = `${w} / ${h}`;
        this.interact(p);
      }
      this.info = el('div', { class: 'info' });
      this.root.append(
        el('div', { class: 'bar' }, el('span', { class: 'group' }, el('span', { text: 'Image' }), ...this.aButtons)),
        el('div', { class: 'bar' }, el('span', { class: 'group' }, el('span', { text: 'Right of the split' }), ...this.bButtons)),
        el('div', { class: 'bar' },
          el('label', { class: 'group' }, el('span', { text: 'Split' }), this.splitInput),
          el('label', { class: 'group' }, el('span', { text: 'Exposure' }), this.evInput, this.evOut),
          el('span', { class: 'group' }, fitB),
          el('span', { class: 'group' }, el('span', { text: 'Right pane' }), ...this.mapButtons)),
        el('div', { class: 'panes' }, this.main, this.mapPane),
        this.info);
      for (const ev of ['pointerenter', 'pointerdown', 'focusin']) this.root.addEventListener(ev, () => activate(this));
      new ResizeObserver(() => { if (this.fitted) this.fit(); else this.applyView(); }).observe(this.main);
    }

    interact(pane) {
      pane.addEventListener('wheel', (e) => {
        e.preventDefault();
        const r = pane.getBoundingClientRect();
        this.zoomAt(e.clientX - r.left, e.clientY - r.top, Math.exp(-e.deltaY * 0.0015));
      }, { passive: false });
      let drag = null;
      pane.addEventListener('pointerdown', (e) => {
        if (e.button !== 0) return;
        drag = { x: e.clientX, y: e.clientY };
        pane.setPointerCapture(e.pointerId);
        pane.classList.add('dragging');
      });
      pane.addEventListener('pointermove', (e) => {
        if (!drag) return;
        this.view.x += e.clientX - drag.x;
        this.view.y += e.clientY - drag.y;
        drag = { x: e.clientX, y: e.clientY };
        this.fitted = false;
        this.applyView();
      });
      const end = (e) => {
        if (!drag) return;
        drag = null;
        pane.classList.remove('dragging');
        if (pane.hasPointerCapture(e.pointerId)) pane.releasePointerCapture(e.pointerId);
      };
      pane.addEventListener('pointerup', end);
      pane.addEventListener('pointercancel', end);
      pane.addEventListener('dblclick', () => this.fit());
    }

    fitScale() {
      const pw = this.main.clientWidth || 1;
      const ph = this.main.clientHeight || 1;
      return Math.min(pw / this.w, ph / this.h);
    }

    fit() {
      const pw = this.main.clientWidth || 1;
      const ph = this.main.clientHeight || 1;
      const z = this.fitScale();
      this.view = { z, x: (pw - this.w * z) / 2, y: (ph - this.h * z) / 2 };
      this.fitted = true;
      this.applyView();
    }

    zoomAt(px, py, k) {
      const v = this.view;
      const fz = this.fitScale();
      const z = Math.min(Math.max(v.z * k, fz / 4), Math.max(64, fz * 4));
      const f = z / v.z;
      this.view = { z, x: px - (px - v.x) * f, y: py - (py - v.y) * f };
      this.fitted = false;
      this.applyView();
    }

    applyView() {
      const { z, x, y } = this.view;
      const t = `translate(${x}px, ${y}px) scale(${z})`;
      for (const l of [this.la, this.lb, this.lm]) l.stage.style.transform = t;
      this.root.dataset.zoom = z.toFixed(4);
    }

    setA(slot) {
      if (!this.resolve(slot)) return this.flash(`${LABEL[slot]}: not in this audit`);
      this.a = slot;
      if (isMethod(slot)) this.last = slot;
      this.update();
    }

    setB(slot) {
      if (!this.resolve(slot)) return this.flash(`${LABEL[slot]}: not in this audit`);
      this.b = slot;
      if (this.split >= 1) this.setSplit(0.5);
      this.update();
    }

    setMap(kind) {
      this.mapKind = kind;
      this.update();
    }

    setSplit(s) {
      this.split = Math.min(1, Math.max(0, s));
      this.splitInput.value = String(this.split * 100);
      this.update();
    }

    setExposure(ev) {
      this.ev = Math.min(8, Math.max(-8, ev));
      this.evInput.value = String(this.ev);
      this.update();
    }

    showRun(j) {
      const r = this.sc.runs[j];
      if (!r || !r.img) return;
      this.runFor[r.method] = j;
      this.setA(r.method);
      activate(this);
      this.root.scrollIntoView({ block: 'nearest' });
    }

    flash(msg) {
      this.info.textContent = msg;
      clearTimeout(this.flashTimer);
      this.flashTimer = setTimeout(() => this.update(), 1500);
    }

    describe(x) {
      if (!x) return '—';
      if (x.run === null || x.map) return x.label;
      const r = this.sc.runs[x.run];
      return `${x.label}: ${fmt(r.seconds, 2)} s, PSNR ${fmt(r.psnr, 2)} dB, ꟻLIP ${fmt(r.flip, 4)}`;
    }

    update() {
      const A = this.resolve(this.a);
      const B = this.resolve(this.b);
      const mapSlot = this.resolve(this.mapKind) ? this.mapKind : (this.resolve('diff') ? 'diff' : 'flip');
      const M = this.resolve(mapSlot);
      const show = (layer, x) => {
        if (x) {
          if (layer.img.getAttribute('src') !== x.src) layer.img.setAttribute('src', x.src);
          layer.root.style.visibility = '';
        } else {
          layer.root.style.visibility = 'hidden';
        }
        layer.root.style.filter = x && !x.map && this.ev !== 0 ? `url(#exposure-${this.index})` : 'none';
      };
      show(this.la, A);
      show(this.lb, this.split < 1 ? B : null);
      show(this.lm, M);
      const k = Math.pow(2, this.ev);
      for (const fn of this.funcs) fn.setAttribute('slope', String(k));
      const pct = `${(this.split * 100).toFixed(2)}%`;
      this.lb.root.style.clipPath = `inset(0 0 0 ${pct})`;
      this.splitLine.style.left = pct;
      this.splitLine.style.display = this.split > 0 && this.split < 1 ? '' : 'none';
      this.labelL.textContent = A ? A.label : '';
      this.labelL.style.display = this.split > 0 ? '' : 'none';
      this.labelR.textContent = B ? B.label : '';
      this.labelR.style.display = this.split < 1 && B ? '' : 'none';
      this.labelM.textContent = M ? M.label : 'no error map in this audit';
      this.evOut.textContent = this.ev === 0 ? '±0 EV' : `${this.ev > 0 ? '+' : '−'}${Math.abs(this.ev)} EV`;
      for (const b of this.aButtons) {
        b.classList.toggle('on', b.dataset.slot === this.a);
        b.disabled = !this.resolve(b.dataset.slot);
      }
      for (const b of this.bButtons) {
        b.classList.toggle('on', b.dataset.slot === this.b && this.split < 1);
        b.disabled = !this.resolve(b.dataset.slot);
      }
      for (const b of this.mapButtons) {
        b.classList.toggle('on', b.dataset.map === mapSlot);
        b.disabled = !this.resolve(b.dataset.map);
      }
      for (const tr of document.querySelectorAll(`tr[data-scene="${this.index}"][data-run]`)) {
        const j = Number(tr.dataset.run);
        tr.classList.toggle('shown', !!A && A.run === j && !A.map);
        tr.classList.toggle('shown-b', !!B && this.split < 1 && B.run === j && !B.map);
      }
      this.info.textContent = `Left: ${this.describe(A)}` + (this.split < 1 ? ` · right of the split: ${this.describe(B)}` : '') + ` · right pane: ${M ? M.label : '—'}`;
      Object.assign(this.root.dataset, { a: this.a, b: this.b, split: this.split.toFixed(4), ev: String(this.ev), map: mapSlot });
    }
  }

  function activate(v) {
    if (active === v) return;
    if (active) active.root.classList.remove('active');
    active = v;
    v.root.classList.add('active');
  }

  for (const root of document.querySelectorAll('.viewer[data-scene]')) {
    const i = Number(root.dataset.scene);
    const sc = DATA.scenes[i];
    if (sc) viewers[i] = new Viewer(root, sc, i);
  }
  const first = viewers.find(Boolean);
  if (first) activate(first);

  function fromHash() {
    const id = decodeURIComponent(location.hash.slice(1));
    const tr = id && document.getElementById(id);
    if (tr && tr.matches('tr[data-run]')) {
      const v = viewers[Number(tr.dataset.scene)];
      if (v) v.showRun(Number(tr.dataset.run));
    } else if (tr && tr.matches('section.scene')) {
      const v = tr.querySelector('.viewer');
      if (v) activate(viewers[Number(v.dataset.scene)]);
    }
  }
  window.addEventListener('hashchange', fromHash);
  fromHash();

  document.addEventListener('click', (e) => {
    if (e.target.closest('a')) return; // links navigate (a run's anchor selects it through hashchange)
    const tr = e.target.closest('tr.link');
    if (!tr) return;
    if (tr.dataset.run !== undefined) {
      const v = viewers[Number(tr.dataset.scene)];
      if (v) {
        history.replaceState(null, '', `#${tr.id}`);
        v.showRun(Number(tr.dataset.run));
      }
    } else if (tr.dataset.href) {
      location.hash = tr.dataset.href;
    }
  });

  document.addEventListener('keydown', (e) => {
    if (e.ctrlKey || e.metaKey || e.altKey || !active) return;
    const t = e.target;
    const inField = t && t.matches && t.matches('input, textarea, select');
    const m = /^(?:Digit|Numpad)([0-7])$/.exec(e.code);
    const v = active;
    if (m) {
      const n = Number(m[1]);
      if (n === 0) v.fit();
      else if (e.shiftKey) v.setB(SLOTS[n - 1]);
      else v.setA(SLOTS[n - 1]);
    } else if (inField && /^Arrow/.test(e.code)) {
      return; // a focused slider moves itself
    } else if (e.code === 'ArrowLeft' || e.code === 'ArrowRight') {
      v.setSplit(v.split + (e.code === 'ArrowLeft' ? -1 : 1) * (e.shiftKey ? 0.1 : 0.02));
    } else if (e.code === 'BracketLeft' || e.code === 'Minus') {
      v.setExposure(v.ev - 0.5);
    } else if (e.code === 'BracketRight' || e.code === 'Equal') {
      v.setExposure(v.ev + 0.5);
    } else if (e.code === 'KeyE') {
      v.setExposure(0);
    } else if (e.code === 'KeyM') {
      v.setMap(v.mapKind === 'flip' ? 'diff' : 'flip');
    } else {
      return;
    }
    e.preventDefault();
  });

  window.irrcacheViewers = viewers;
})();
