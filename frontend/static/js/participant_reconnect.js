// A lost connection (the network, or the server's 503 while its database is away): the page
// says so and sends the same request again by itself, waiting longer each time (the server's
// Retry-After when it gives one, else 1, 2, 4 ... s, at most 30 s). An answer is idempotent
// on the server, so sending it again can never count it twice.

import { formatNumber, t } from "./participant_util.js";

const MAX_DELAY_MS = 30000;

export function reconnectDelay(attempt, retryAfterSeconds) {
  const backoff = Math.min(MAX_DELAY_MS, 1000 * 2 ** Math.max(0, attempt - 1));
  if (retryAfterSeconds > 0) return Math.min(MAX_DELAY_MS, Math.max(1000 * retryAfterSeconds,
    backoff / 2));
  return backoff;
}

export function connectionLostText(sending, delayMs) {
  const seconds = formatNumber(Math.max(1, Math.round(delayMs / 1000)));
  return t(sending ? "lost_answer_retrying" : "lost_load_retrying", { seconds });
}
