// mfpipe.show: the notebook widget (an anywidget ES module). The kernel sets the model's
// `frame` (PNG or JPEG bytes) and `meta` (frame i of n, format, backend); this draws each frame
// into an <img> of the pipeline's size and acknowledges it, so the kernel sends the next one
// only when this one is shown. Drag: orbit; shift- or right-drag: pan; wheel: zoom; click:
// focus the depth of field; double-click: back to the pipeline's camera. Moves are sent as the
// viewer page's messages (mfpipe/viewer/protocol.py) over the widget's comm.

function render({ model, el }) {
  const box = document.createElement("div");
  box.className = "mfpipe-show";
  box.style.cssText = "position: relative; display: inline-block; line-height: 0";
  const image = document.createElement("img");
  image.alt = "mfpipe view";
  image.draggable = false;
  image.style.cssText = "touch-action: none; cursor: grab; user-select: none";
  const status = document.createElement("span");
  status.className = "mfpipe-status";
  status.style.cssText = "position: absolute; left: 4px; bottom: 4px; padding: 1px 4px;" +
    "font: 11px sans-serif; line-height: 1.3; color: #fff; background: rgba(0, 0, 0, 0.5);" +
    "white-space: nowrap; pointer-events: none";  // over the image, never in a drag's way
  box.append(image, status);
  el.append(box);

  let url = null;
  function size() {
    image.style.width = `${model.get("width")}px`;
    image.style.height = `${model.get("height")}px`;
  }
  function draw() {
    const data = model.get("frame");
    const meta = model.get("meta");
    if (!data || data.byteLength === 0) return;
    const next = URL.createObjectURL(new Blob([data], { type: `image/${meta.format}` }));
    image.onload = () => {
      if (url) URL.revokeObjectURL(url);
      url = next;
      el.dataset.frame = String(meta.frame);
      model.send({ type: "ack" });
    };
    image.src = next;
    status.textContent = `frame ${meta.frame} of ${meta.frames} · ${meta.backend}`;
  }
  function told(message) {
    if (message.type === "error") status.textContent = message.message;
  }

  // Moves are summed and sent at most once per animation frame.
  let pending = null;
  function flush() { if (pending) { model.send(pending); pending = null; } }
  function move(type, dx, dy) {
    if (pending && pending.type === type) { pending.dx += dx; pending.dy += dy; }
    else { flush(); pending = { type, dx, dy, moving: true }; requestAnimationFrame(flush); }
  }

  let drag = null;
  image.addEventListener("pointerdown", (event) => {
    image.setPointerCapture(event.pointerId);
    drag = { x: event.clientX, y: event.clientY, x0: event.clientX, y0: event.clientY,
             pan: event.shiftKey || event.button === 2 };
  });
  image.addEventListener("pointermove", (event) => {
    if (!drag) return;
    const dx = event.clientX - drag.x, dy = event.clientY - drag.y;
    drag.x = event.clientX; drag.y = event.clientY;
    move(drag.pan ? "pan" : "orbit", dx, dy);
  });
  function release(event) {
    if (!drag) return;
    const click = !drag.pan && Math.hypot(event.clientX - drag.x0, event.clientY - drag.y0) < 3;
    drag = null;
    flush();
    model.send({ type: "rest" });
    const rect = image.getBoundingClientRect();
    const u = (event.clientX - rect.left) / rect.width, v = (event.clientY - rect.top) / rect.height;
    if (click && u >= 0 && u <= 1 && v >= 0 && v <= 1) model.send({ type: "focus", u, v });
  }
  image.addEventListener("pointerup", release);
  image.addEventListener("pointercancel", release);
  image.addEventListener("contextmenu", (event) => event.preventDefault());
  image.addEventListener("dblclick", () => model.send({ type: "reset" }));
  let wheeling = null;
  image.addEventListener("wheel", (event) => {
    event.preventDefault();
    const factor = Math.min(Math.max(Math.exp(event.deltaY * 0.001), 0.2), 5);
    model.send({ type: "zoom", factor, moving: true });
    clearTimeout(wheeling);
    wheeling = setTimeout(() => model.send({ type: "rest" }), 200);
  }, { passive: false });

  model.on("change:frame", draw);
  model.on("change:width", size);
  model.on("change:height", size);
  model.on("msg:custom", told);
  size();
  draw();
  return () => {
    model.off("change:frame", draw);
    model.off("change:width", size);
    model.off("change:height", size);
    model.off("msg:custom", told);
    if (url) URL.revokeObjectURL(url);
  };
}

export default { render };
