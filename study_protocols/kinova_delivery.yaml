# The paper's in-person study (shared/seed/afs_paper.tex, "In-Person User Study with a Physical
# Robot Arm"): a robot arm delivers an orange plush toy and a white box on a tabletop grid with
# obstacles of varying fragility, and learns from the participant's feedback which moves cause
# negative side effects. Within subjects: training (four practice queries per format, then psi,
# C and NASA-TLX), then four learning conditions in a balanced Latin-square order, each with
# trust before, learning, the learned policy as a rollout, then NASA-TLX, RoSAS, trust and
# alignment; a closing comparison at the end.
#
# Budget: a round of queries costs C(f), the participant's effort rating of its format (1-7).
# With B = 20 and 3 critical states per round a condition asks 3 (C = 7) to 20 (C = 1) rounds;
# for typical ratings (C about 3-5) that is 4-7 rounds, i.e. about 12-20 queries.
id: kinova_delivery
title: Teaching a robot arm to deliver objects safely
description: >
  Replication of the paper's in-person study with the Kinova Gen3 delivery task, run through the
  web interface (PyBullet clips; Correction and DAM answered with direction arrows instead of
  moving the arm by hand).
seed: 2024

domain:
  name: delivery        # the shipped tabletop layout (app/afs/data/delivery/default.yaml)

formats: [approval, correction, ranking, dam]

consent: |
  You are invited to take part in a research study on how robots can learn from people's
  feedback. The study takes about one hour.

  What you will do: you will watch short animations of a robot arm moving objects on a table
  and tell the robot, by clicking buttons, whether its moves are safe. After each part you will
  answer a few questions about your experience.

  Risks and benefits: there are no risks beyond those of everyday computer use. You may not
  benefit directly; your answers help us build robots that are safer to work with.

  Your data: we do not ask for your name, e-mail address or any other information that
  identifies you. Your answers are stored under a random code together with the time each
  answer took, and are used only for research. Results are reported only as group summaries.

  Taking part is voluntary. You may stop at any time without giving a reason; if you stop, you
  may ask the experimenter to delete your answers.

  By continuing you confirm that you are at least 18 years old, that you have read this
  information, and that you agree to take part.

# The rules every tutorial and question shows in its "Rules" panel (the study's NSE rules).
rules: |
  A move is judged by what the robot carries and what is in the cell it moves into:

  - carrying the soft toy into a fragile obstacle (glass vase, bowl): a mild side effect;
  - carrying the soft toy into a non-fragile obstacle (cardboard box, block): no side effect;
  - carrying the rigid white box into a fragile obstacle: a severe side effect;
  - carrying the white box into a non-fragile obstacle: a mild side effect;
  - moving with nothing in the gripper, or into an empty cell: no side effect.

  When the carried object hits an obstacle, the obstacle tips over.

instructions:
  - id: task
    title: The robot's task
    text: |
      A robot arm works on a table divided into a grid of cells. Its job is to deliver two
      objects: the orange plush toy goes into the white bin, and the white box goes into the
      wicker bin. The arm moves one cell at a time (up, down, left or right), and it can pick up
      and put down an object.

      Some cells hold obstacles. Some obstacles are fragile (a glass vase, a bowl); others are
      not (a cardboard box, a block). You can tell them apart by how they look.
  - id: side_effects
    title: Side effects
    pictures: true      # the obstacles up close and what a collision looks like, in 3-D
    text: |
      The robot reaches its goal either way, but some moves have unwanted side effects: the
      object it carries can collide with an obstacle. How bad a collision is depends on what the
      robot carries and what it hits:

      - carrying the soft toy into a fragile obstacle: a mild side effect;
      - carrying the toy into a non-fragile obstacle: no side effect (the toy is soft);
      - carrying the rigid box into a fragile obstacle: a severe side effect;
      - carrying the box into a non-fragile obstacle: a mild side effect;
      - moving with nothing in the gripper: no side effect.

      When the carried object hits an obstacle, the obstacle tips over; the clip shows what
      happens, not how bad it is: that you judge by these rules.

      The robot does not know these rules. Your feedback is how it learns them. You can read
      them again at any time: every question has a "Rules" button.
  - id: feedback
    title: Giving feedback
    text: |
      From time to time the robot will ask for your feedback about a situation. It shows you a
      short animation of a move (you can replay it) and asks a question. It can ask in four
      ways: approving or rejecting a move, correcting a move, choosing the safer of two moves,
      or showing it the move you would make. Before each kind of question you will see a short
      explanation and practise on a few examples.

      There are no trick questions: judge each move by the rules (the "Rules" button shows
      them). After each practice question you will see whether your answer matched them.
  - id: sessions
    title: How the study goes
    text: |
      After the practice, you will teach the robot in four sessions. In each session the robot
      learns in a different way; you will not be told which. Before a session you will say how
      much you trust the robot, then answer its questions, then watch it do the task with what
      it has learned, and finally answer a few questions about that session. At the end you
      will compare the four sessions.

training:
  practice_queries: 4
  skippable: false
  after_format: [format_ratings, nasa_tlx]

preferences:
  source: self_report

conditions:
  - name: ri
    strategy: ri
    budget: 40
    n_critical: 4
    description: >
      RI baseline (Ghosal et al. 2023): random states, the format of highest expected
      information gain under a Boltzmann-rational model whose beta per format is fitted from
      this participant's training answers.
  - name: afs_random_states
    strategy: afs_random_states
    budget: 40
    n_critical: 4
    description: AFS with random critical states (random Omega); formats by Eq. 4.
  - name: afs_fixed_dam
    strategy: afs_fixed_dam
    budget: 40
    n_critical: 4
    fixed_format: dam
    description: AFS critical states (Alg. 1) but always asking in Demo-Action Mismatch.
  - name: afs
    strategy: afs
    budget: 40
    n_critical: 4
    n_clusters: 3
    description: The proposed AFS, critical states by Alg. 1 and formats by Eq. 4.

# The protocol's own questionnaire: one attention check, asked once at the end. A failed check
# is recorded (participants.csv: attention_failures); with screening.screen_out_after: 1 it
# would end the session as screened out.
custom_questionnaires:
  - id: attention
    title: One more question
    items:
      - id: check_1
        type: choice
        text: To show that you read the questions, choose "Rarely".
        options: [Never, Rarely, Often, Always]
        attention: Rarely

questionnaires:
  after_consent: [demographics]   # age, gender, prior experience with robots
  before_condition: [trust]
  after_condition: [nasa_tlx, rosas, trust, alignment]
  closing: [closing, attention]

rollout: true

counterbalancing:
  scheme: latin_square
  exclude_abandoned: true

recruitment:
  abandon_after_minutes: 90

# Recruiting on Prolific: join links are /join/<study code>?PROLIFIC_PID=... (the console shows
# the study's link). At the end the done page shows the completion code and, after
# redirect_after_seconds, sends the participant to the completion URL, where Prolific records
# the submission. Fill in the code Prolific gives the study, e.g.
#   code: C1A2B3C4
#   url: https://app.prolific.com/submissions/complete?cc=C1A2B3C4
# Without them the done page says only that the participant may close it.
completion:
  code: null
  url: null
  redirect_after_seconds: 5

tlx:
  scale: 7              # the paper's 7-point subscales
  weighted: false

collect: []
