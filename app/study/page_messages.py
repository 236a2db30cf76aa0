"""Every word the participant page's scripts write themselves, by the key the scripts look up.

The page data carries :func:`page_messages` of the study's language (``t(key)`` in the scripts
reads it); ``{name}`` marks a value the script fills in. There is no other copy of these texts.
"""

from __future__ import annotations

from app.study.i18n import N_, gettext_for

MESSAGES: dict[str, str] = {
    # the page frame (participant.js)
    "saving": N_("Saving your answer\u2026"),
    "loading": N_("Loading\u2026"),
    "lost_answer_retrying": N_("Your answer could not be sent: the connection to the study "
                               "server was lost. Nothing is lost: trying again by itself in "
                               "{seconds} s (or press Retry)."),
    "lost_load_retrying": N_("The study could not be loaded: the connection to the study server "
                             "was lost. Trying again by itself in {seconds} s (or press "
                             "Retry)."),
    "out_of_date": N_("This page was out of date; here is your current step."),
    "not_accepted": N_("Your answer was not accepted: {problems}. Please check it and try "
                       "again."),
    "stopped": N_("This session cannot go on for now. Please contact the researcher."),
    "bad_link": N_("This link does not open a study session. Please check that you copied the "
                   "whole link, or contact the experimenter."),
    "server_error": N_("The study server had a problem (error {status}). Your earlier answers "
                       "are saved. Please wait a moment and press Retry."),
    "retry": N_("Retry"),
    "not_loaded": N_("Your session has not been loaded yet."),
    "about_session": N_("About your session"),
    "cannot_show_step": N_("This step cannot be shown."),
    "finished": N_("Finished"),
    "progress": N_("About {percent} done"),
    "rules": N_("Rules"),
    "practice": N_("Practice"),
    "session": N_("Session"),
    "session_of": N_("{session} of {n}"),
    "time_left": N_("Time left: {minutes} min"),
    "chosen": N_("\u201c{name}\u201d is chosen: press Enter to send it, or choose another "
                 "answer."),
    # done
    "redirect_in": N_("Taking you back to the study platform in {seconds} s\u2026"),
    "redirecting": N_("Taking you back to the study platform\u2026"),
    # answers as the feedback page repeats them
    "no_side_effect": N_("No side effect"),
    "mild": N_("Mild"),
    "severe": N_("Severe"),
    "you_skipped": N_("You skipped this question."),
    "yes_safe": N_("Yes, it is safe"),
    "no_not_safe": N_("No, it is not safe"),
    "accept_move": N_("Accept the robot's move"),
    "own_move_severity": N_(", and its own move: {severity}"),
    "instead": N_("Instead: {move}{severity}"),
    "about_the_same": N_("About the same"),
    "move_n_safer_named": N_("Move {n} ({move}) is safer"),
    "show_move": N_("Show: {move}"),
    "practice_of": N_("Practice: {title}"),
    "verdict_none": N_("No answer this time: here is what the rules say."),
    "verdict_yes": N_("Well done: that is what the rules say."),
    "verdict_no": N_("The rules say something else here. Have a look at why."),
    # tutorials
    "pick_keys": N_("On a keyboard, the key shown on a button picks that answer and Enter "
                    "sends it."),
    "watch_clip": N_("Watch the short clip of the robot's move. Replay (R) shows it again."),
    "howto_approval": N_("Answer Yes (Y) if the move is safe, or No (N) if it causes a side "
                         "effect."),
    "howto_annotated_approval": N_("Say how bad its side effect is: No side effect (1), Mild "
                                   "(2) or Severe (3)."),
    "watch_robot_move": N_("Watch the clip of the move the robot would make."),
    "if_safe_accept": N_("If it is safe, press Accept (A)."),
    "howto_correction": N_("If it is not, press the arrow button of the safe move the robot "
                           "should make instead."),
    "howto_annotated_correction": N_("If it is not, press the arrow button of a safe move, "
                                     "then say how bad the robot's own move would be: Mild "
                                     "(2) or Severe (3)."),
    "ranking_two_clips": N_("Two clips show two moves the robot could make, side by side."),
    "howto_ranking": N_("Choose the safer one: Move 1 (key 1) or Move 2 (key 2). If both are "
                        "equally safe, or equally harmful, choose About the same (key 3) where "
                        "it is offered."),
    "dam_picture": N_("The picture shows where the robot is and what it holds; the robot does "
                      "not show you what it plans to do."),
    "howto_dam": N_("Show it a safe move with the arrow buttons."),
    "hand_keys": N_("Where the robot can pick up or put down an object, buttons for that "
                    "appear too: Pick up (P), Put down (D)."),
    "before_practice": N_("Before the practice"),
    "instructions": N_("Instructions"),
    "table_picture": N_("The table the robot works on"),
    "practice_note": N_("Next come a few practice questions of this kind, so that you get to "
                        "know them; after each, you see what the rules say. The robot starts "
                        "learning after the practice."),
    "legend_gripper": N_("the robot's gripper (the end of the arm)"),
    "legend_robot": N_("the robot"),
    "legend_object": N_("the {object}"),
    "legend_object_delivered": N_("the {object} (to be delivered)"),
    "legend_fragile": N_("{label} - fragile (red dashed outline)"),
    "legend_not_fragile": N_("{label} - not fragile"),
    "legend_arrow": N_("the white dotted arrow: the move the robot shows you"),
    "table_holds": N_("The table holds: {labels}."),
    # the player of a run
    "run_summary": N_("The robot makes {n} moves: {moves}."),
    "robot_doing_task": N_("The robot doing the task"),
    "play_run": N_("Play the robot's run"),
    "play": N_("Play"),
    "pause": N_("Pause"),
    "back": N_("Back"),
    "next": N_("Next"),
    "move_k_of_n": N_("Move {k} of {n}"),
    "robot_starts": N_("Where the robot starts"),
    "after_move": N_("After move {k}: {move}"),
    "start_n_moves": N_("Start ({n} moves)"),
    # queries
    "robot_move": N_("The robot's move: {move}"),
    "or_choose_safe": N_("Or choose a safe move instead:"),
    "move_n_safer": N_("Move {n} is safer"),
    "where_robot_is": N_("Where the robot is"),
    "where_robot_is_now": N_("Where the robot is now"),
    "show_safe_move": N_("Show the robot a safe move:"),
    "query_cannot_show": N_("This question cannot be shown. Please tell the researcher."),
    "replay_both": N_("Replay both"),
    "replay": N_("Replay"),
    "skip": N_("Skip"),
    "move_n": N_("Move {n}: {move}"),
    "how_bad_own": N_("You chose {move}. How bad would the robot's own move ({own}) be?"),
    "table_label": N_("Picture of the table"),
    # Translators: the letter marking the goal cell of a grid picture (German: Z, for Ziel).
    "goal_mark": N_("G"),
    # the sides of a board seen at an angle, written at the picture's corners
    "side_up": N_("UP"),
    "side_down": N_("DOWN"),
    "side_left": N_("LEFT"),
    "side_right": N_("RIGHT"),
    # questionnaires
    "before_you_start": N_("Before you start"),
    "about_practice": N_("About the practice"),
    "last_questions": N_("Last questions"),
    "answer_every": N_("Please answer every question."),
    "choose_answer": N_("Please choose an answer."),
    "one_unanswered": N_("One question is not answered yet."),
    "n_unanswered": N_("{n} questions are not answered yet."),
    "some_refused": N_("Some answers were not accepted; please check them."),
    "this_session": N_("This session"),
    "session_learned": N_("{session}: what the robot learned"),
    "slider_unset": N_("Not answered yet: move the slider"),
    "slider_unset_value": N_("not answered yet"),
    # what a screen reader reads for a slider: its question and its two ends
    "slider_range": N_("{text} ({low} to {high})"),
    "your_answer_value": N_("Your answer: {value}"),
    "item_optional": N_("{text} (optional)"),
    "char_count": N_("{n} of {max} characters"),
    # describing pictures and moves
    "where": N_("column {x}, row {y}"),
    "fragile_label": N_("{label} (fragile)"),
    "arm": N_("The arm"),
    "robot": N_("The robot"),
    "at": N_("{robot} is at {where}."),
    "at_on": N_("{robot} is at {where} (on the {here})."),
    "at_holding": N_("{robot} is at {where}, holding the {object}."),
    "at_on_holding": N_("{robot} is at {where} (on the {here}), holding the {object}."),
    "edge": N_("Then {robot} tries to move {direction}, but it is at the edge and stays where "
               "it is."),
    "moves_empty": N_("Then {robot} moves {direction} to {where}, an empty cell."),
    "moves_into": N_("Then {robot} moves {direction} to {where}, into the cell with the "
                     "{what}."),
    "moves_carrying_empty": N_("Then {robot} moves {direction} carrying the {object} to "
                               "{where}, an empty cell."),
    "moves_carrying_into": N_("Then {robot} moves {direction} carrying the {object} to "
                              "{where}, into the cell with the {what}."),
    "picks": N_("Then {robot} picks up the object in its cell."),
    "puts_down": N_("Then {robot} puts down the {object}."),
    "does": N_("Then {robot} does: {action}."),
}


def page_messages(language: str) -> dict[str, str]:
    """:data:`MESSAGES` in ``language``, for the page data."""
    _ = gettext_for(language)
    return {key: _(text) for key, text in MESSAGES.items()}
