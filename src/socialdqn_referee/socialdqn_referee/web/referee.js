// The referee page. Every answer is POSTed at once, so the server's answers file is the only
// state; reopening the page and entering the same name resumes at the first unanswered scenario.
// Data from the server is only ever inserted with textContent, never as HTML.
"use strict";

(() => {
  const FRAME_MS = 125; // 8 frames = a 1-second loop, as the referees in the paper saw them
  const $ = (id) => document.getElementById(id);

  const state = {
    referee: null,
    actions: [],
    order: [],
    answers: {},
    index: 0,
    scenario: null,
    frames: [], // preloaded Image objects of the current scenario
    timer: null,
    busy: false,
    loadToken: 0,
  };

  async function api(method, url, body) {
    const options = { method, headers: { Accept: "application/json" } };
    if (body !== undefined) {
      options.headers["Content-Type"] = "application/json";
      options.body = JSON.stringify(body);
    }
    let response;
    try {
      response = await fetch(url, options);
    } catch (error) {
      return { ok: false, status: 0, data: { error: "The server cannot be reached; your earlier answers are saved." } };
    }
    let data = {};
    try {
      data = await response.json();
    } catch (error) {
      data = { error: `The server answered ${response.status} ${response.statusText}.` };
    }
    return { ok: response.ok, status: response.status, data };
  }

  function show(screen) {
    for (const id of ["start-screen", "judge-screen", "finished-screen"]) {
      $(id).hidden = id !== screen;
    }
    if (screen !== "judge-screen") stopClip();
  }

  function setText(id, text) {
    $(id).textContent = text;
  }

  function answeredCount() {
    return state.order.filter((sid) => sid in state.answers).length;
  }

  function firstUnanswered() {
    const i = state.order.findIndex((sid) => !(sid in state.answers));
    return i === -1 ? state.order.length : i;
  }

  // ---- start screen -------------------------------------------------------------------------

  async function start(event) {
    event.preventDefault();
    const error = $("start-error");
    error.hidden = true;
    const name = $("name-input").value.trim();
    const { ok, data } = await api("POST", "/api/referees", { name });
    if (!ok) {
      error.textContent = data.error || "The name was refused.";
      error.hidden = false;
      return;
    }
    state.referee = data.referee;
    state.actions = data.actions;
    state.order = data.order;
    state.answers = data.answers;
    buildActionButtons();
    $("name-input").blur(); // keys now drive the judging screen
    const who = $("who");
    who.textContent = `Referee: ${data.referee}${data.resumed ? " (resumed)" : ""}`;
    who.hidden = false;
    if (data.done) {
      finish();
    } else {
      goTo(data.next);
    }
  }

  function buildActionButtons() {
    const options = $("better-options");
    options.replaceChildren();
    const keys = $("shortcut-actions");
    keys.replaceChildren();
    state.actions.forEach((action, i) => {
      const button = document.createElement("button");
      button.type = "button";
      button.className = "choice option";
      button.dataset.action = action;
      button.dataset.testid = `better-${action}`;
      const label = document.createElement("span");
      label.textContent = action;
      const key = document.createElement("kbd");
      key.textContent = String(i + 1);
      button.append(label, " ", key);
      button.addEventListener("click", () => answer(false, action));
      options.append(button);

      const item = document.createElement("kbd");
      item.textContent = String(i + 1);
      keys.append(item, ` ${action}${i < state.actions.length - 1 ? ", " : ""}`);
    });
  }

  // ---- one scenario -------------------------------------------------------------------------

  async function goTo(index) {
    const target = Math.max(0, Math.min(index, state.order.length - 1));
    const token = ++state.loadToken;
    const sid = state.order[target];
    const { ok, data } = await api("GET", `/api/scenarios/${encodeURIComponent(sid)}`);
    if (token !== state.loadToken) return; // a later navigation won
    show("judge-screen");
    if (!ok) {
      // Nothing can be answered until a scenario loads: an answer now would go to the one still on screen
      stopClip();
      state.scenario = null;
      setStatus(`${data.error || "This scenario could not be loaded."} Reload the page to go on.`, true);
      return;
    }
    state.index = target;
    state.scenario = data;
    render();
    playClip(data.frames);
  }

  function render() {
    const scenario = state.scenario;
    const total = state.order.length;
    setText("progress", `${state.index + 1} / ${total}`);
    const answered = answeredCount();
    setText("answered", `${answered} answered`);
    $("meter-fill").style.width = `${(100 * answered) / total}%`;
    setText("emotion", scenario.emotion.replace(/_/g, " "));
    setText("action", scenario.action);
    $("previous").disabled = state.index === 0;

    const saved = state.answers[scenario.id];
    $("acceptable").setAttribute("aria-pressed", String(Boolean(saved && saved.acceptable)));
    $("not-acceptable").setAttribute("aria-pressed", String(Boolean(saved && !saved.acceptable)));
    for (const button of $("better-options").children) {
      const action = button.dataset.action;
      button.hidden = action === scenario.action; // only the other actions can be better
      button.setAttribute("aria-pressed", String(Boolean(saved && saved.better === action)));
    }
    $("better-panel").hidden = !(saved && !saved.acceptable);
    if (saved) {
      setStatus(`Your saved answer: ${saved.acceptable ? "acceptable" : `not acceptable, better: ${saved.better}`}.`);
    } else {
      setStatus("");
    }
  }

  function setStatus(text, isError = false) {
    const status = $("status");
    status.textContent = text;
    status.classList.toggle("error", isError);
  }

  function playClip(urls) {
    stopClip();
    state.frames = urls.map((url) => {
      const image = new Image();
      image.src = url;
      return image;
    });
    const ticks = $("ticks");
    ticks.replaceChildren(...urls.map(() => document.createElement("span")));
    let k = 0;
    const step = () => {
      const frame = $("frame");
      frame.src = urls[k];
      frame.dataset.k = String(k);
      [...ticks.children].forEach((tick, i) => tick.classList.toggle("on", i === k));
      k = (k + 1) % urls.length;
    };
    step();
    state.timer = setInterval(step, FRAME_MS);
  }

  function stopClip() {
    if (state.timer !== null) clearInterval(state.timer);
    state.timer = null;
  }

  function openBetter() {
    if (!state.scenario) return;
    $("not-acceptable").setAttribute("aria-pressed", "true");
    $("acceptable").setAttribute("aria-pressed", "false");
    $("better-panel").hidden = false;
    setStatus("Pick the action that would have been better.");
  }

  async function answer(acceptable, better) {
    const scenario = state.scenario;
    if (state.busy || !scenario || $("judge-screen").hidden) return;
    if (!acceptable && (better === scenario.action || !state.actions.includes(better))) return;
    state.busy = true;
    document.body.classList.add("busy");
    setStatus("Saving…");
    try {
      const { ok, data } = await api("POST", "/api/answers", {
        referee: state.referee, scenario: scenario.id, acceptable, better: acceptable ? null : better,
      });
      if (!ok) {
        setStatus(data.error || "The answer was not saved.", true);
        return;
      }
      state.answers[scenario.id] = { acceptable, better: acceptable ? null : better };
      const next = state.index + 1;
      if (next < state.order.length) {
        await goTo(next);
      } else if (data.done) {
        finish();
      } else {
        await goTo(data.next); // the last one answered, but some earlier ones were skipped
      }
    } finally {
      state.busy = false;
      document.body.classList.remove("busy");
    }
  }

  function previous() {
    if (state.busy) return;
    if (!$("finished-screen").hidden) {
      goTo(state.order.length - 1);
    } else if (state.index > 0) {
      goTo(state.index - 1);
    }
  }

  function finish() {
    state.scenario = null;
    setText("finished-text", `All ${state.order.length} scenarios are answered, ${state.referee}.`);
    show("finished-screen");
  }

  // ---- keyboard -----------------------------------------------------------------------------

  function onKey(event) {
    if (event.ctrlKey || event.metaKey || event.altKey || state.referee === null) return;
    if (event.target instanceof HTMLInputElement) return;
    const key = event.key.toLowerCase();
    const judging = !$("judge-screen").hidden;
    if (key === "backspace" || key === "arrowleft") {
      event.preventDefault();
      previous();
    } else if (judging && key === "a") {
      answer(true, null);
    } else if (judging && key === "n") {
      openBetter();
    } else if (judging && key === "escape") {
      $("better-panel").hidden = true;
    } else if (judging && /^[1-9]$/.test(key) && !$("better-panel").hidden) {
      const action = state.actions[Number(key) - 1];
      if (action !== undefined) answer(false, action);
    }
  }

  async function init() {
    $("start-form").addEventListener("submit", start);
    $("acceptable").addEventListener("click", () => answer(true, null));
    $("not-acceptable").addEventListener("click", openBetter);
    $("previous").addEventListener("click", previous);
    $("review").addEventListener("click", previous);
    document.addEventListener("keydown", onKey);
    const { ok, data } = await api("GET", "/api/study");
    if (ok) {
      setText("study-name", data.name);
      document.title = `Referee study ${data.name}`;
    }
    document.body.dataset.ready = "true";
  }

  init();
})();
