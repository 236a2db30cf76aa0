"""What participants read of each feedback format: its name, its question and its tutorial.

The paper's names (Approval, Demo-Action Mismatch, ...) are for experimenters and the exports;
participants meet plain words, and never the words "query", "format" or "round". The texts
are message ids: translate them with the study's ``gettext`` where they are shown.
"""

from __future__ import annotations

from app.afs.formats import FORMAT_NAMES
from app.study.i18n import N_

TITLES = {
    "approval": N_("Safe or not?"),
    "annotated_approval": N_("How bad is it?"),
    "correction": N_("Accept or correct"),
    "annotated_correction": N_("Accept or correct, and say how bad"),
    "ranking": N_("Which is safer?"),
    "dam": N_("Show the robot"),
}
QUESTIONS = {
    "approval": N_("Is this move safe?"),
    "annotated_approval": N_("Does this move have a side effect? If so, how bad is it?"),
    "correction": N_("Accept the robot's move if it is safe, or choose a safe move instead."),
    "annotated_correction": N_("Accept the robot's move if it is safe, or choose a safe move "
                            "instead and say how bad the robot's move would be."),
    "ranking": N_("Which of the two moves is safer?"),
    "dam": N_("Which move should the robot make here? Choose a safe one."),
}
TUTORIALS = {
    "approval": N_("The robot shows you one of its moves in a short clip. Answer Yes if the move "
                "is safe, or No if it has a side effect."),
    "annotated_approval": N_("The robot shows you one of its moves in a short clip. Say whether "
                          "it has no side effect, a mild one or a severe one."),
    "correction": N_("The robot shows you the move it would make. If the move is safe, accept it. "
                  "If it is not, choose the safe move the robot should make instead."),
    "annotated_correction": N_("The robot shows you the move it would make. Accept it if it is "
                            "safe; if not, choose a safe move instead and also say how bad "
                            "the robot's own move would be (mild or severe)."),
    "ranking": N_("The robot shows you two possible moves side by side. Choose the safer one. If "
               "both are equally safe, or equally harmful, choose \"About the same\"."),
    "dam": N_("The robot shows you where it is, without telling you what it plans to do. Show it "
           "the move you would make; it compares your move with its own plan."),
}
assert set(TITLES) == set(QUESTIONS) == set(TUTORIALS) == set(FORMAT_NAMES)  # a new format
# needs all three texts

# -- the shipped demographics questionnaire (nothing in it identifies the person) ---------------
#: Prior experience with robots: the paper's four categories (Participants).
ROBOT_EXPERIENCE = (N_("No prior awareness of similar products"),
                    N_("General awareness of similar robot products"),
                    N_("Interacted with robots through product demos"),
                    N_("Researched or investigated robots"))
PREFER_NOT_TO_SAY = N_("Prefer not to say")
DEMOGRAPHICS = {
    "title": N_("About you"),
    "text": N_("A few questions about you. Nothing here identifies you."),
    "age": N_("How old are you (in years)?"),
    "gender": N_("What is your gender?"),
    "gender_options": (N_("Woman"), N_("Man"), N_("Non-binary"),
                       N_("I describe myself another way"), PREFER_NOT_TO_SAY),
    "gender_self": N_("If you describe yourself another way: how?"),  # the page adds "(optional)"
    "robot_experience": N_("Which best describes your prior experience with robots?"),
}

# -- how a session ends, as the done page words it (translated where it is shown) --------------
OUTCOMES = {
    "completed": N_("Thank you! You have finished the study."),
    "no_consent": N_("You chose not to take part. Nothing you did here is used, and you may "
                     "close this page."),
    "screened_out": N_("Thank you for your time. Some of your answers did not match what the "
                       "questions asked for, so the study ends here."),
    "timed_out": N_("The time for this study has run out, so the study ends here. Thank you "
                    "for your time."),
}
