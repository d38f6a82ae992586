// The participant's page: one screen per phase; every answer goes to the server at once
// (see oeg_ros/human/study/server.py). The state lives on the server: this page only shows it.
"use strict";
let study = null;
let state = null;
let pending = null; // the reply to the last prediction, shown until "Next"

function $(id) { return document.getElementById(id); }
function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

async function api(name, body) {
  const opts = body === undefined ? {} : { method: "POST", headers: { "Content-Type": "application/json" },
                                           body: JSON.stringify(body) };
  for (let attempt = 0; ; attempt++) {
    const r = await fetch("/api/" + name, opts);
    if (r.status === 429 && attempt < 5) { await new Promise((ok) => setTimeout(ok, 1000)); continue; }
    let data = null;
    try { data = await r.json(); } catch (e) { data = { error: "the server said " + r.status }; }
    if (!r.ok) throw new Error(data.error || ("the server said " + r.status));
    return data;
  }
}

function showError(err) { const e = $("error"); e.hidden = !err; e.textContent = err ? String(err.message || err) : ""; }

function show(screen) {
  for (const s of document.querySelectorAll("main > section")) s.hidden = s.id !== "screen-" + screen;
}

async function call(name, body) {
  showError(null);
  try { return await api(name, body); } catch (err) { showError(err); throw err; }
}

function render(st) {
  state = st;
  if (st.code) {
    localStorage.setItem("oeg-study-code", st.code);
    $("code").textContent = st.code; $("code-line").hidden = false;
  }
  if (st.phase === "done") localStorage.removeItem("oeg-study-code"); // the next person on this browser starts afresh
  document.body.dataset.phase = st.phase;
  show(st.phase);
  if (st.phase === "task") renderTask(st);
  if (st.phase === "tlx") renderTlx(st);
}

function renderTask(st) {
  $("step-title").textContent = "Step " + (st.step + 1) + " of " + st.steps;
  const now = st.explanations.filter((e) => e.step === st.step);
  $("said").hidden = now.length === 0;
  $("said-now").replaceChildren(...now.map((e) => el("li", "", e.sentence)));
  $("told").replaceChildren(...st.explanations.map((e) => el("li", "", e.sentence)));
  $("history").replaceChildren(...st.history.map((h) => {
    const li = el("li");
    li.append(el("span", "mono", h.robot), document.createTextNode(h.choice === h.robot ? "  (as you expected)" : ""));
    return li;
  }));
  const box = $("options");
  box.replaceChildren();
  const choices = st.options.concat([null]);
  choices.forEach((opt, i) => {
    const label = el("label", opt === null ? "unknown" : "");
    const input = el("input");
    input.type = "radio"; input.name = "choice"; input.id = "choice-" + i;
    input.value = opt === null ? "" : opt;
    input.addEventListener("change", () => { $("submit").disabled = false; });
    label.append(input, document.createTextNode(" " + (opt === null ? "I do not know" : opt)));
    box.append(label);
  });
  $("submit").disabled = true;
  $("ask").hidden = false; $("outcome").hidden = true;
}

async function submitPrediction() {
  const picked = document.querySelector("input[name=choice]:checked");
  if (!picked) return;
  $("submit").disabled = true;
  const choice = picked.value === "" ? null : picked.value;
  try {
    pending = await call("predict", { code: state.code, step: state.step, choice: choice });
  } catch (err) { $("submit").disabled = false; return; }
  $("robot-did").textContent = pending.robot;
  $("verdict").textContent = choice === null ? "" : (choice === pending.robot ? "As you expected." : "You expected " + choice + ".");
  const after = pending.after || [];
  $("said-after").hidden = after.length === 0;
  $("said-end").replaceChildren(...after.map((e) => el("li", "", e.sentence)));
  $("ask").hidden = true; $("outcome").hidden = false;
  document.body.dataset.outcome = String(pending.step);
}

function renderTlx(st) {
  const item = study.tlx.find((t) => t.item === st.item);
  $("tlx-name").textContent = item.name;
  $("tlx-question").textContent = item.question;
  $("tlx-low").textContent = item.low; $("tlx-high").textContent = item.high;
  $("tlx-slider").value = "50"; $("tlx-value").textContent = "50";
  $("tlx-count").textContent = "(question " + (st.answered + 1) + " of " + study.tlx.length + ")";
  $("tlx-slider").dataset.item = st.item;
}

async function start() {
  study = await call("study");
  $("title").textContent = study.title;
  $("consent-text").textContent = study.consent;
  $("intro-text").textContent = study.intro;
  for (const img of document.querySelectorAll("img.picture")) img.src = study.picture;
  $("consent-box").addEventListener("change", () => { $("start").disabled = !$("consent-box").checked; });
  $("start").addEventListener("click", async () => render(await call("join", { consent: true })));
  $("resume").addEventListener("click", async () => {
    render(await call("state", { code: $("resume-code").value.trim().toUpperCase() }));
  });
  $("intro-done").addEventListener("click", async () => render(await call("intro", { code: state.code })));
  $("submit").addEventListener("click", submitPrediction);
  // The next step is shown now: ask for it (the server notes when each step was first shown).
  $("next").addEventListener("click", async () => { pending = null; render(await call("state", { code: state.code })); });
  $("tlx-slider").addEventListener("input", () => { $("tlx-value").textContent = $("tlx-slider").value; });
  $("tlx-next").addEventListener("click", async () => {
    render(await call("tlx", { code: state.code, item: $("tlx-slider").dataset.item, value: Number($("tlx-slider").value) }));
  });
  $("finish").addEventListener("click", async () => render(await call("comment", { code: state.code, text: $("comment").value })));
  const saved = localStorage.getItem("oeg-study-code");
  if (saved) {
    $("resume-code").value = saved;
    try { render(await api("state", { code: saved })); return; } catch (err) { localStorage.removeItem("oeg-study-code"); }
  }
  show("consent");
  document.body.dataset.phase = "consent";
}

start();
