# The dashboard's lessons: one per figure of W. Bartelmus's paper, in its order.
# Schema, an example and how to write your own: docs/lessons.md.
# Check a file with:  gearcore lessons --check FILE
version: 1
title: The paper's figures, Fig. 2 to Fig. 17
lessons:
  - id: fig2
    preset: fig2
    title: Fig. 2
    caption: Dynamic factor over three mesh periods of a drive running far below its mesh resonance.
    focus: Kd
    text: >
      The mesh frequency (327 Hz) is a seventh of the mesh mode (2334 Hz), so the force
      follows the tooth stiffness almost quasi-statically: it rises where one pair carries
      the load alone (the middle of each period) and small ripples at the natural period
      T_n ride on it. One period looks like the next because every tooth is alike. The
      paper compares this shape with a force measured on a test rig (Rettig, 1977, its
      Fig. 1); that recording is not part of this laboratory, so judge the shape by its
      parts: the single-contact plateau and the T_n ripple.
    notes: >
      Ask for the ratio T/T_n before they count ripples (about 7). The prediction is
      about the level of the plateau: the dynamic part is small far from resonance.
    task:
      question: How far above the nominal force does the force rise in this run?
      measure: {kind: peak, signal: Kd, of: max}
      predict:
        kind: range
        choices:
          - {label: "less than 10 % above (K_d below 1.1)", max: 1.1}
          - {label: "10 to 50 % above (K_d 1.1 to 1.5)", min: 1.1, max: 1.5}
          - {label: "more than 50 % above (K_d over 1.5)", min: 1.5}
      explain: >
        The peak is the single-contact plateau plus the small T_n ripple: far below
        resonance the mesh barely amplifies the stiffness change.

  - id: fig3
    preset: fig3
    title: Fig. 3
    caption: "Dynamic factor when the mesh frequency meets the mesh mode: one tall peak in every mesh period."
    focus: Kd
    text: >
      Here the pinion turns six times faster (5880 rpm) and the teeth are 30 % softer, so
      the mesh frequency (1960 Hz) equals the mesh mode: N = 1.00. The small ripples of
      Fig. 2 have become one large swing per mesh period, K_d reaching about 1.9. A single
      distinct peak per tooth pair is the mark of a run at resonance. Check N in the status
      line.
    task:
      question: >
        Make the teeth stiffer, C = 2.0e9 N/m: the mesh mode moves up, away from the mesh
        frequency (N falls to about 0.84). What happens to the largest K_d?
      measure: {kind: peak, signal: Kd, of: max}
      change:
        params: {C: 2.0e9}
        by: student
        text: Set the mesh stiffness C to 2.0e9 N/m with its slider or field.
      predict:
        kind: direction
        tolerance: 0.02
        choices: {higher: It grows, lower: It shrinks, same: It stays about the same}
      explain: Away from resonance the once-per-period swing loses most of its amplification.

  - id: fig4
    preset: fig4
    title: Fig. 4
    caption: "A run made unstable by tooth errors: the force drops to zero once per mesh period and rings at the natural period."
    focus: Kd
    text: >
      An error of 80 µm that peaks early in the period (a = 0.1) throws the pinion forward
      faster than the teeth can follow: shortly after each peak the force falls to zero (the
      flanks separate) and then swings back to more than twice the nominal force. Count the
      oscillations inside one mesh period: six to seven, close to the ratio T/T_n = 7.1.
      The natural period, not the mesh period, now sets the look of the signal.

  - id: fig5
    preset: fig5
    title: Fig. 5
    caption: Largest dynamic factor in steady running as the tooth error grows, for three error modes.
    focus: Kd
    text: >
      Each point is the largest K_d of one steady run. For the two full-profile modes the
      curve stays flat up to about 10 µm: at this load the change from two pairs to one pair
      in contact already makes a transmission error of about 9 µm, and a smaller tooth error
      cannot outgrow it. Past that the peak climbs with the error, by far fastest for the
      steep error (a = 0.1). The hollow mode (0.5; -e; 0) is not a mirror image of
      (0.5; e; 0): the error's swing is added to the swing the stiffness change already
      makes, and flipping its sign changes where the two reinforce each other.
    notes: The Sweep view's "Fig. 5" button draws the three curves (it takes 33 steady runs).

  - id: fig9
    preset: fig9
    title: Fig. 9
    caption: "Run-up, free rotation, rising load and constant load of the default drive with a damped coupling: the whole run, then period 4 and period 1 zoomed."
    focus: Da
    text: >
      Start with the overview: the motor pulls the gear up to speed in about a quarter of a
      second (K_d peaks near 2.3 at the breakdown torque), the gear idles, the load ramps up
      and holds. Then zoom into period 4 and lay Δa over K_d: the acceleration difference has
      nearly the force's shape, the velocity difference does not. In the run-up zoom the
      mesh period and the short natural period T_n show together.
    task:
      question: "Set the coupling damping C_s to 0: will Δa follow K_d more or less closely in period 4?"
      measure: {kind: pearson, a: Kd, b: Da, period: 4}
      change:
        params: {C_s: 0.0}
        by: button
      predict:
        kind: direction
        tolerance: 0.005
        choices: {higher: More closely, lower: Less closely, same: About as closely}
      explain: >
        The coupling's damper takes energy out of the pinion in step with its velocity, not
        with the force; without it, the acceleration is shaped by the force alone.

  - id: fig10
    preset: fig10
    title: Fig. 10
    caption: The same run as Fig. 9 with no damping in the coupling.
    focus: Da
    text: >
      Without coupling damping nothing calms the motor's torsional swing during the run-up:
      the motor speed swings at 78 Hz (every 13 ms, the torsional mode of motor and shaft),
      the teeth part and strike on both flanks (K_d from -4 to 5), so the main period of the
      run-up zoom is that swing, not the mesh period. In period 4 the reward is the closest
      likeness of Δa to K_d of all our runs: compare panel (c) with Fig. 9 (d).
    task:
      question: "Damp the coupling again, C_s = 500 N m s/rad: how closely will Δa follow K_d in period 4?"
      measure: {kind: pearson, a: Kd, b: Da, period: 4}
      change:
        params: {C_s: 500.0}
        by: student
        text: Set the coupling damping C_s to 500 N m s/rad.
      predict:
        kind: direction
        tolerance: 0.005
        choices: {higher: More closely, lower: Less closely, same: About as closely}

  - id: fig11
    preset: fig11
    title: Fig. 11
    caption: "An error that peaks at a tenth of the mesh period (a gear not yet run in, or a worn bearing): error function, force and Δa in periods 4 and 1, the error-free gear in grey (orange here)."
    focus: Da
    pin: {label: no tooth error, params: {e1_um: 0.0}}
    draw: {kind: error_function}
    text: >
      The error now climbs in a tenth of the mesh period and falls over the other nine
      tenths (the drawing above the text). The orange curve (grey in the paper) is the same gear
      without any tooth error, so where blue leaves orange is the error's own doing: each of its two
      corners starts a train of ringing in Δa, one as a period begins and one a tenth of a
      period later. The period is split unequally, 0.1 and 0.9, unlike the even halves of
      the (0.5; 10; 0) mode of Fig. 9.

  - id: fig12
    preset: fig12
    title: Fig. 12
    caption: "Deterioration spread over all teeth: every tooth's error drawn at random, more so as r grows; error function, Δa and A_d for each r."
    focus: Ad
    draw: {kind: error_function, vary: {param: r, values: [0.1, 0.3, 1.0]}}
    text: >
      With r = 0 every tooth has the same 10 µm error; r mixes in a random part,
      e_i = [1 - r(1 - l_i)] e1, until at r = 1 each tooth's error is anywhere between 0 and
      10 µm: the three small drawings show one pinion revolution of the error function for
      r = 0.1, 0.3 and 1. Watch one pinion revolution of A_d: its tooth-to-tooth scatter
      about the average mesh-period shape grows with r. Δa scatters by the same amount: in
      our model A_d is as good a measure of this change as Δa, not a better one.
    task:
      question: "Raise r from 0.3 to 1: does the tooth-to-tooth spread of A_d grow, shrink or stay?"
      measure: {kind: spread, signal: Ad}
      change:
        params: {r: 1.0}
        by: button
      predict:
        kind: direction
        tolerance: 0.005
        choices: {higher: It grows, lower: It shrinks, same: It stays about the same}

  - id: fig13
    preset: fig13
    title: Fig. 13
    caption: "A slightly cracked tooth (stiffness 0.68 C): K_d, Δa and K_d1 over one pinion revolution, the healthy gear in grey (orange here)."
    focus: Kd
    pin: {label: healthy gear, params: {faults: []}}
    text: >
      Tooth 5 meshes from t = 65 T. Against the orange healthy run its periods differ by less
      than half of the signal's normal swing in each period (0.4 of the peak-to-peak value):
      visible when you know where to look, easy to miss when you don't.
    task:
      question: "Around one pass of the cracked tooth, how many mesh periods of K_d depart from the healthy run by more than a tenth of its swing?"
      measure: {kind: disturbed_periods, signal: Kd, threshold: 0.1}
      predict:
        kind: range
        choices:
          - {label: "one: the cracked tooth's own period", max: 1.5}
          - {label: "two to four", min: 1.5, max: 4.5}
          - {label: "five or more", min: 4.5}
      explain: >
        The cracked tooth shares the load with its neighbours on either side, so the change
        reaches into the periods before and after its own.

  - id: fig14
    preset: fig14
    title: Fig. 14
    caption: "A deeply cracked tooth (stiffness 0.25 C): K_d, Δa and K_d1, the healthy gear in grey (orange here)."
    focus: Da
    pin: {label: healthy gear, params: {faults: []}}
    text: >
      Now the faulty tooth stands out at a glance: where it should carry the load alone it
      yields, the pinion runs ahead and the next pair takes the load with a jolt three times
      the healthy swing. K_d, Δa and K_d1 tell the same story at the same tooth.

  - id: fig15
    preset: fig15
    title: Fig. 15
    caption: "A nearly broken-through crack (stiffness 0.075 C): K_d, Δa and A_d, the healthy gear in grey (orange here)."
    focus: Ad
    pin: {label: healthy gear, params: {faults: []}}
    text: >
      At the faulty tooth the teeth part and strike. Δa is disturbed once: within a few mesh
      periods it is back on the orange healthy curve. K_d and A_d are not: with the coupling
      undamped (C_s = 0, the paper's condition) the blow sets the motor and the input shaft
      swinging and nothing calms that swing, so the force stays off the orange curve by a
      tenth of its swing for most of the revolution, and A_d, which divides by the input
      moment, with it.
    task:
      question: "Damp the coupling, C_s = 50 N m s/rad (the healthy run pinned again with the same damping): will fewer or more mesh periods of K_d stay off the healthy run?"
      measure: {kind: disturbed_periods, signal: Kd, threshold: 0.1}
      change:
        params: {C_s: 50.0}
        by: button
      predict:
        kind: direction
        tolerance: 0.5
        choices: {lower: Fewer, higher: More, same: About as many}
      explain: >
        One fault, one disturbance holds here for Δa, and for K_d only with a damped
        coupling: the damper calms the swing the blow started.

  - id: fig16
    preset: fig16
    title: Fig. 16
    caption: "A tooth broken off: force, acceleration and the two normalised factors over one pinion revolution, the healthy gear in grey (orange here)."
    focus: Kd1
    pin: {label: healthy gear, params: {faults: []}}
    text: >
      With the tooth gone nothing holds the pinion in the single-contact zone: it flies
      through the backlash and the next tooth strikes, then rebounds onto the back flank.
      K_d and Δa draw that blow. K_d1 and A_d do not: the blow also unloads the input shaft
      for a moment, and dividing by an input moment near zero turns both into tall spikes
      that no longer follow the force.
    task:
      question: How hard does the next tooth strike? Guess the largest K_d of this run.
      measure: {kind: peak, signal: Kd, of: max}
      predict:
        kind: range
        choices:
          - {label: below 3 times the nominal force, max: 3}
          - {label: 3 to 10 times, min: 3, max: 10}
          - {label: more than 10 times, min: 10}

  - id: fig17
    preset: fig17
    title: Fig. 17
    caption: "A pitted tooth: the pit in the error function, then the acceleration, the force and the two normalised factors, the healthy gear in grey (orange here)."
    focus: Kd1
    pin: {label: healthy gear, params: {faults: []}}
    draw: {kind: error_function}
    text: >
      The pit lowers the error of tooth 5 by 20 µm in the middle of its period, where it
      carries the load alone (the dip in the drawing above the text), so the force drops
      there and rebounds when the pit ends. In our model every signal, K_d1 and A_d
      included, shows this at the pitted tooth and the one after it and nowhere else. The
      paper reports that K_d1 and A_d do not map a pit one-to-one; this model does not
      reproduce that for a pit of this size, because here the input moment barely changes
      while the pitted tooth passes, so dividing by it cannot distort the picture.
    notes: >
      The paper's claim about K_d1 and A_d and the pit is not reproduced by this model (see
      the project's paper notes, "Fig. 17"); say so to the class rather than hunting for it.
