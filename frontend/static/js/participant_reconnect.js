// A lost connection (the network, or the server's 503 while its database is away): the page
// says so and sends the same request again by itself, waiting longer each time (the server's
// Retry-After when it gives one, else 1, 2, 4 ... s, at most 30 s). An answer is idempotent
// on the server, so sending it again can never count it twice.

const MAX_DELAY_MS = 30000;

export function reconnectDelay(attempt, retryAfterSeconds) {
  const backoff = Math.min(MAX_DELAY_MS, 1000 * 2 ** Math.max(0, attempt - 1));
  if (retryAfterSeconds > 0) return Math.min(MAX_DELAY_MS, Math.max(1000 * retryAfterSeconds,
    backoff / 2));
  return backoff;
}

export function connectionLostText(sending, delayMs) {
  const seconds = Math.max(1, Math.round(delayMs / 1000));
  return (sending ? "Your answer could not be sent: the connection to the study server " +
    "was lost. Nothing is lost: " : "The study could not be loaded: the connection to the " +
    "study server was lost. ") + `Trying again by itself in ${seconds} s (or press Retry).`;
}
