"""What a participant reads when a page cannot go on: a paused or ended session, and a
recruitment link that opens no session.

The texts are message ids, translated where they are shown: in the study's language, or in
English when the link names no study.
"""

from __future__ import annotations

from app.study.i18n import N_

#: A participant status -> what the participant reads as soon as their page loads.
STATUS_MESSAGES = {
    "paused": N_("Your session is paused for now. Your answers so far are saved: please come "
                 "back to this page later, or wait until the researcher tells you that you can "
                 "go on."),
    "withdrawn": N_("Your part in this study has ended, so there are no more questions for "
                    "you. Thank you for your time. If you have questions, please contact the "
                    "researcher."),
}

#: Why a recruitment link opened no session (the HTTP status the API answers with) -> the
#: page's title and sentence.
JOIN_PROBLEMS = {
    404: (N_("This study link is not valid"),
          N_("Please check that you copied the whole link from the recruitment site. If it "
             "still does not work, please contact the researcher through that site.")),
    422: (N_("This link is missing your participant ID"),
          N_("Please open the study from the recruitment site: the link it gives you carries "
             "your participant ID. Go back to the study's page there and open the link "
             "again.")),
    409: (N_("This study is not taking new participants"),
          N_("Thank you for your interest. The study has all the participants it needs; "
             "please return it on the recruitment site.")),
    429: (N_("Many people are joining right now"),
          N_("Please wait a minute, then open the link from the recruitment site again. "
             "Nothing was lost: you have not started the study yet.")),
}
