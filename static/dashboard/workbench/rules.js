// The rule editor: one line a rule, validated by the server's parser as the expert types.
(() => {
  const list = document.getElementById("rules");
  const status = document.getElementById("rules-status");
  const saveButton = document.getElementById("rules-save");
  const lint = document.getElementById("lint");
  let rules = [];
  let dirty = false;
  let timer = null;

  function el(tag, props = {}, children = []) {
    const node = Object.assign(document.createElement(tag), props);
    children.forEach((child) => node.append(child));
    return node;
  }

  function render() {
    list.replaceChildren(...rules.map((rule, index) => {
      const text = el("input", { className: "rule-text", value: rule.text, spellcheck: false });
      text.setAttribute("aria-label", `Rule ${index + 1}`);
      text.addEventListener("input", () => { rule.text = text.value; changed(); });
      const enabled = el("input", { type: "checkbox", checked: rule.enabled, title: "Rule in use" });
      enabled.setAttribute("aria-label", `Rule ${index + 1} in use`);
      enabled.addEventListener("change", () => { rule.enabled = enabled.checked; changed(true); });
      const weight = el("input", { type: "number", className: "rule-weight", min: 0, max: 1, step: 0.05, value: rule.weight });
      weight.setAttribute("aria-label", `Weight of rule ${index + 1}`);
      weight.addEventListener("input", () => { rule.weight = Number(weight.value); changed(); });
      const button = (label, title, action) => {
        const b = el("button", { type: "button", className: "quiet", textContent: label, title });
        b.setAttribute("aria-label", `${title} ${index + 1}`);
        b.addEventListener("click", action);
        return b;
      };
      const row = el("div", { className: "rule-row" }, [
        enabled, text, weight,
        button("↑", "Move up rule", () => move(index, -1)),
        button("↓", "Move down rule", () => move(index, 1)),
        button("✕", "Remove rule", () => { rules.splice(index, 1); changed(true); }),
      ]);
      const item = el("li", { className: rule.enabled ? "" : "disabled" }, [row, el("p", { className: "rule-error", hidden: true })]);
      item.dataset.index = String(index);
      return item;
    }));
  }

  function move(index, by) {
    const to = index + by;
    if (to < 0 || to >= rules.length) return;
    [rules[index], rules[to]] = [rules[to], rules[index]];
    changed(true);
  }

  function changed(redraw = false) {
    dirty = true;
    status.textContent = "not saved yet";
    if (redraw) render();
    clearTimeout(timer);
    timer = setTimeout(validate, 200);
  }

  function showErrors(errors) {
    const byLine = new Map(errors.map((e) => [e.line, e]));
    list.querySelectorAll("li").forEach((item, index) => {
      const error = byLine.get(index + 1);
      const box = item.querySelector(".rule-error");
      item.classList.toggle("invalid", Boolean(error));
      box.hidden = !error;
      if (!error) return box.replaceChildren();
      const where = error.column ? `column ${error.column}: ` : "";
      const parts = [`Line ${error.line}, ${where}${error.message}`];
      box.replaceChildren(parts[0]);
      if (error.valid && error.valid.length) {
        box.append(". Valid: ", el("span", { className: "valid", textContent: error.valid.join(", ") }));
      }
    });
    saveButton.disabled = errors.length > 0;
  }

  async function validate() {
    const { data } = await Workbench.post(Workbench.urls.validate, { rules });
    showErrors(data.errors || []);
    if (data.errors && data.errors.length) status.textContent = `${data.errors.length} rule(s) cannot be read`;
  }

  async function save() {
    dirty = false;
    const { ok, data } = await Workbench.edit(Workbench.urls.rules, { rules });
    if (!ok) {
      dirty = true;
      showErrors(data.errors || []);
      status.textContent = data.error;
      return;
    }
    status.textContent = "saved";
  }

  function showLint(findings) {
    if (!findings.length) {
      lint.replaceChildren(el("li", { textContent: "No findings: every rule can fire and every input is covered." }));
      return;
    }
    lint.replaceChildren(...findings.map((f) => el("li", { className: f.level, textContent: `${f.level}: ${f.message}` })));
  }

  document.getElementById("rule-add").addEventListener("click", () => {
    rules.push({ text: "", weight: 1, enabled: true });
    changed(true);
    list.querySelector("li:last-child input.rule-text").focus();
  });
  saveButton.addEventListener("click", save);
  document.addEventListener("draft:state", (event) => {
    showLint(event.detail.lint);
    if (dirty) return;
    rules = event.detail.rules.map((r) => ({ ...r }));
    dirty = false;
    render();
  });
})();
