// The draft page's shared state: loaded from the server, replaced by every accepted edit.
const Workbench = (() => {
  const root = document.getElementById("workbench");
  const token = root.querySelector("[name=csrfmiddlewaretoken]").value;
  let state = null;

  async function post(url, body) {
    const response = await fetch(url, {
      method: "POST",
      credentials: "same-origin",
      headers: { "Content-Type": "application/json", "X-CSRFToken": token },
      body: JSON.stringify(body),
    });
    const data = await response.json();
    return { ok: response.ok, data };
  }

  function set(next) {
    state = next;
    document.dispatchEvent(new CustomEvent("draft:state", { detail: state }));
  }

  async function load() {
    const response = await fetch(root.dataset.state, { credentials: "same-origin" });
    set(await response.json());
  }

  // An edit: on success the server's new state replaces ours, else its message is returned.
  async function edit(url, body) {
    const { ok, data } = await post(url, body);
    if (ok) set(data);
    return { ok, data };
  }

  return { urls: root.dataset, post, edit, load, get state() { return state; } };
})();

document.addEventListener("DOMContentLoaded", () => Workbench.load());
