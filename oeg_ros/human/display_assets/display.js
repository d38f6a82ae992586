// The live display: one WebSocket, a snapshot on connect, then events (see oeg_ros/human/display_state.py).
"use strict";
const state = { planId: null, steps: [], status: {}, verdicts: {}, explained: {} };
// Everything the page did, in order: the browser test reads it (window.oegLog).
window.oegLog = [];
let socket = null;

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

// A step in words (display_state.py gives each its text); its PDDL is the detail line and the tooltip.
function stepText(s) {
  return s.text || (s.action === null ? "report that I am done" : [s.action].concat(s.args).join(" "));
}

function stepPddl(s) {
  return s.action === null ? "" : "(" + [s.action].concat(s.args).join(" ") + ")";
}

// The timeline is built once per plan; later events only update a step's marks, so a
// "Why?" button is never replaced under the pointer.
function buildTimeline() {
  const ol = document.getElementById("timeline");
  ol.replaceChildren();
  document.getElementById("plan-id").textContent = state.planId ? state.planId : "";
  for (const s of state.steps) {
    const li = el("li");
    li.id = "step-" + s.index;
    li.dataset.index = s.index;
    const why = el("button", "why", "Why?");
    why.addEventListener("click", () => ask(s.index));
    const text = el("span", "text");
    text.append(el("span", "words", stepText(s)), el("span", "pddl", stepPddl(s)));
    text.title = stepPddl(s);
    li.append(el("span", "num", String(s.index)), text, el("span", "marks"), why);
    if (s.action !== null) li.append(whyNotButton(s.index));
    ol.append(li);
    updateStep(s.index);
  }
}

function updateStep(index) {
  const li = document.getElementById("step-" + index);
  if (!li) return;
  const st = state.status[index];
  li.classList.toggle("running", st === "EXECUTING");
  li.classList.toggle("done", st === "SUCCEEDED");
  li.classList.toggle("failed", st === "FAILED");
  li.classList.toggle("explained", Boolean(state.explained[index]));
  const marks = li.querySelector(".marks");
  marks.replaceChildren();
  if (state.explained[index]) marks.append(el("span", "badge expl", "explained"));
  if (st) marks.append(el("span", "badge status", st.toLowerCase()));
  const v = state.verdicts[index];
  if (v === true) marks.append(el("span", "verdict ok", "as expected"));
  if (v === false) marks.append(el("span", "verdict surprise", "surprise"));
  if (st === "EXECUTING") li.scrollIntoView({ block: "nearest" });
  // "Why not…?" is for steps still to come: hidden once the step has started.
  const whyNot = li.querySelector("button.why-not");
  if (whyNot) whyNot.hidden = Boolean(st);
  if (st) closeMenu(index);
}

// -- "Why not…?": ask the explainer which foils the person's model allows there, offer them, ask about one.
const wanted = new Set();  // steps whose menu this page asked for (the options answer goes to every page)

function whyNotButton(index) {
  const b = el("button", "why-not", "Why not…?");
  b.addEventListener("click", () => {
    wanted.add(index);
    send({ type: "question", kind: "why_not", plan_id: state.planId, step: index });
  });
  return b;
}

function showMenu(ev) {
  if (ev.plan_id !== state.planId || !wanted.has(ev.index)) return;
  wanted.delete(ev.index);
  const li = document.getElementById("step-" + ev.index);
  if (!li) return;
  closeMenu(ev.index);
  const menu = el("div", "foils");
  menu.id = "foils-" + ev.index;
  if (!ev.options.length) menu.append(el("span", "none", ev.sentence));
  for (const f of ev.options) {
    const pddl = "(" + [f.action].concat(f.args).join(" ") + ")";
    const b = el("button", "foil", f.text || pddl);  // words; the PDDL on hover
    b.title = pddl;
    b.dataset.action = f.action;
    b.addEventListener("click", () => {
      closeMenu(ev.index);
      send({ type: "question", kind: "why_not", plan_id: state.planId, step: ev.index,
                   foil: { action: f.action, args: f.args } });
    });
    menu.append(b);
  }
  li.after(menu);
}

function closeMenu(index) {
  const old = document.getElementById("foils-" + index);
  if (old) old.remove();
}

function whatNext() {
  let next = 0;
  while (state.status[next] && next < state.steps.length - 1) next++;
  send({ type: "question", kind: "what_next", plan_id: state.planId, step: next });
}

function send(question) {
  window.oegLog.push({ type: "ask", index: question.step, status: question.kind, t: performance.now() });
  if (socket && socket.readyState === WebSocket.OPEN && state.planId) socket.send(JSON.stringify(question));
}

function addHistory(ev) {
  const ol = document.getElementById("history");
  let li;
  if (ev.type === "explanation") li = el("li", "explanation-entry", "step " + ev.index + ": " + ev.sentence);
  else if (ev.type === "answer") {
    const asked = { why_not: "Why not? ", what_next: "What next? " }[ev.question] || "Why? ";
    li = el("li", "answer-entry", asked + "step " + ev.index + ": " + ev.sentence);
  }
  else if (ev.type === "event") li = el("li", "event-entry", ev.sentence);
  else if (ev.type === "verdict" && ev.explicable === false) {
    const s = ev.plan_id === state.planId ? state.steps.find((x) => x.index === ev.index) : undefined;
    li = el("li", "surprise", "step " + ev.index + (s ? " (" + stepText(s) + ")" : "") + " surprised the human");
  }
  if (li) ol.prepend(li);
}

function handle(ev) {
  window.oegLog.push({ type: ev.type, index: ev.index, status: ev.status, t: performance.now() });
  switch (ev.type) {
    case "snapshot":
      state.planId = ev.plan_id; state.steps = ev.steps || []; state.explained = {};
      state.status = {}; for (const k in ev.status) state.status[+k] = ev.status[k];
      state.verdicts = {}; for (const k in ev.verdicts) state.verdicts[+k] = ev.verdicts[k];
      document.getElementById("history").replaceChildren();
      for (const h of ev.history) {
        if (h.type === "explanation" && h.plan_id === state.planId) state.explained[h.index] = h.sentence;
        if (h.type === "explanation") document.getElementById("current").textContent = h.sentence;
        addHistory(h);
      }
      if (ev.summary) showSummary(ev.summary);
      break;
    case "plan":
      state.planId = ev.plan_id; state.steps = ev.steps; state.status = {}; state.verdicts = {}; state.explained = {};
      break;
    case "explanation":
      if (ev.plan_id === state.planId) state.explained[ev.index] = ev.sentence;
      document.getElementById("current").textContent = ev.sentence;
      addHistory(ev);
      break;
    case "answer": {
      if (ev.answer === "options") { showMenu(ev); break; }
      const a = document.getElementById("answer");
      a.hidden = false; a.textContent = ev.sentence; a.dataset.index = ev.index;
      addHistory(ev);
      break;
    }
    case "step":
      if (ev.plan_id === state.planId) state.status[ev.index] = ev.status;
      break;
    case "verdict":
      if (ev.plan_id === state.planId) state.verdicts[ev.index] = ev.explicable;
      addHistory(ev);
      break;
    case "event":
      document.getElementById("current").textContent = ev.sentence;
      addHistory(ev);
      break;
    case "summary":
      showSummary(ev.summary);
      break;
    case "error":
      console.warn("display:", ev.message);
      break;
  }
  if (ev.type === "snapshot" || ev.type === "plan") buildTimeline();
  else if (ev.index !== undefined && ev.index !== null) updateStep(ev.index);
}

function showSummary(s) {
  let text = "Finished: " + s.steps + " steps, " + s.explanations + " explanations, " + s.surprises + " surprises";
  if (s.predicted_share !== undefined && s.predicted_share !== null) {
    text += ", predicted share " + Number(s.predicted_share).toFixed(3);
  }
  document.getElementById("summary").textContent = text + ".";
}

function ask(index) {
  window.oegLog.push({ type: "ask", index: index, status: socket ? socket.readyState : null, t: performance.now() });
  if (socket && socket.readyState === WebSocket.OPEN && state.planId) {
    socket.send(JSON.stringify({ type: "question", plan_id: state.planId, step: index }));
  }
}

function connect() {
  const conn = document.getElementById("connection");
  socket = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws");
  socket.onopen = () => { conn.textContent = "live"; conn.className = "on"; };
  socket.onmessage = (m) => handle(JSON.parse(m.data));
  socket.onclose = (e) => {
    window.oegLog.push({ type: "closed", index: e.code, status: e.reason, t: performance.now() });
    conn.textContent = "reconnecting…";
    conn.className = "off";
    setTimeout(connect, 1000);
  };
}

document.getElementById("what-next").addEventListener("click", whatNext);
connect();
