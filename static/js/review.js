// The conflict page's review keys and the "then open the next unreviewed" preference.
// Every action goes through the review form of the conflict on screen (its URL names that conflict), and a
// form is sent once: a key pressed again while the next page loads cannot land on another conflict.
"use strict";

const THEN_KEY = "review.thenNext";

function typing() {
  const element = document.activeElement;
  return element && (["INPUT", "TEXTAREA", "SELECT"].includes(element.tagName) || element.isContentEditable);
}

function setUpReview() {
  const form = document.getElementById("review-form");
  if (!form) return;
  const then = document.getElementById("review-then");
  // The server keeps the preference from each action; a change without an action is kept here too.
  const stored = window.localStorage.getItem(THEN_KEY);
  if (then && stored !== null) then.checked = stored === "1";
  if (then) then.addEventListener("change", () => window.localStorage.setItem(THEN_KEY, then.checked ? "1" : "0"));

  let sent = false;
  for (const target of document.querySelectorAll("#review-form, #undo-form")) {
    target.addEventListener("submit", (event) => {
      if (sent) { event.preventDefault(); return; }
      sent = true;
      document.body.classList.add("review-sending");
    });
  }
  const press = (id) => {
    const button = document.getElementById(id);
    if (button && !button.disabled && !sent) button.click();
  };
  const follow = (id) => {
    const link = document.getElementById(id);
    if (link && !sent) { sent = true; window.location.href = link.href; }
  };
  document.addEventListener("keydown", (event) => {
    if (typing() || event.ctrlKey || event.metaKey || event.altKey || event.repeat) return;
    const actions = {
      c: () => press("review-confirm"),
      r: () => press("review-reject"),
      0: () => press("review-reset"),
      u: () => press("review-undo"),
      "[": () => follow("nav-previous"),
      "]": () => follow("nav-next"),
      n: () => follow("next-unreviewed"),
    };
    const action = actions[event.key];
    if (action) { event.preventDefault(); action(); }
  });
}

setUpReview();
