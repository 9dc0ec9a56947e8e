# Table 2 (paper §6.2) as a plot: actual false-alarm rate against the target, per mesh and level.
set terminal pngcairo size 1100,450 font ",10"
set output results.'/table2.png'
set datafile separator ','
set multiplot layout 1,2 title "False-alarm rate over random keys on unmarked meshes (paper Table 2; residual feature, l=all: every level in one test)"
sel(pf, mode) = sprintf("< awk -F, -v pf=%s -v m=%s -v f=residual 'NR>1 && $6==pf && $13==f && $7==\"exact\" {i++} NR>1 && $6==pf && $7==m && $13==f {print i\",\"$1\" l=\"$2\",\"$9\",\"$10\",\"$11\",\"$12}' '%s/table2.csv'", pf, mode, results)
set ylabel "actual false-alarm rate"
set xtics rotate by -30
set key top left opaque
set grid ytics
set offsets 0.5, 0.5, 0, 0
# The paper's column only where one of our meshes has a paper figure (the bunny).
has_paper = int(system(sprintf("awk -F, 'NR>1 && $12 != \"\" {k++} END {print k+0}' '%s/table2.csv'", results)))
do for [pf in "0.01 0.001"] {
  set title sprintf("target P_f = %s", pf)
  set yrange [0:*]
  cmd = 'plot sel(pf, "exact") using 1:4:5 with filledcurves lc rgb "#dddddd" title "95 % band of a calibrated detector", ' . \
        '"" using 1:3:xtic(2) with linespoints pt 7 ps 1.2 lc rgb "#1f77b4" title "ours, exact threshold", ' . \
        'sel(pf, "paper") using ($1 + 0.12):3 with linespoints pt 5 ps 1.2 lc rgb "#d62728" title "ours, paper eq. 19", '
  if (has_paper) { cmd = cmd . 'sel(pf, "exact") using 1:($6 > 0 ? $6 : 1/0) with points pt 9 ps 1.6 lc rgb "black" title "paper (Caltech bunny)", ' }
  cmd = cmd . '(pf + 0) with lines dt 2 lc rgb "black" title "target"'
  eval cmd
}
unset multiplot
