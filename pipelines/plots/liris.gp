# Experiment 8 (pipelines/liris.sh): detection rate of the LIRIS benchmark's attack grid, one
# column per mesh, one row per attack cell in the grid's order (liris.csv is written mesh by
# mesh, each with the same ncells rows). Colour = fraction of the keys detected; each cell is
# labelled with its rate and the mean z = ρ/σ of the detector (absent when no key was readable).
# Input: results/liris.csv; output: results/liris.png. Set by the script: results, ncells, nkeys.
if (!exists("results")) results = "results"
if (!exists("ncells")) ncells = 23
if (!exists("nkeys")) nkeys = 10
file = results."/liris.csv"

set datafile separator ","
stats file skip 1 using 0 nooutput
nmeshes = int(STATS_records / ncells)

# Column and row names: the meshes in file order (with their marked level from liris_marked.csv),
# the cells from the first mesh's rows.
meshes = system("awk -F, 'NR > 1 && $1 != last { printf \"%s \", $1; last = $1 }' ".file)
levels = system("awk -F, 'NR > 1 { printf \"%s:%s \", $2, $3 }' ".results."/liris_marked.csv")
cells = system("awk -F, -v n=".ncells." 'NR > 1 && NR <= n + 1 { printf \"%s|%s \", $2, $3 }' ".file)

set terminal pngcairo size (560 + 150 * nmeshes), 1020 font "Sans,10"
set output results."/liris.png"
set title "LIRIS benchmark attack grid: detection rate of the mark\n(wm-embed, wm-detect defaults: γ for MRMS 0.02 %, residual feature, P_f = 10^{-8})\ncell label: detection rate, mean z = ρ/σ over the keys" font "Sans,11" offset 0, 2.5
set tmargin 10

row(n) = ncells - 1 - int(n) % ncells    # top row = first cell of the grid
col(n) = int(int(n) / ncells)
# Tic labels are formats: a literal percent sign is written twice.
cell(a, p) = a eq "none" ? "none (marked file)" : \
             a eq "noise" ? sprintf("noise %s %%%%", p) : \
             a eq "laplacian" ? sprintf("Laplacian smoothing, %s it.", p) : \
             a eq "quantize" ? sprintf("quantization %s bits", p) : \
             a eq "similarity" ? "similarity (random)" : \
             a eq "reorder" ? "vertex/face reorder" : \
             a eq "subdivide_midpoint" ? "midpoint subdivision, 1 level" : \
             a eq "subdivide_loop" ? "Loop subdivision, 1 level" : \
             a eq "simplify" ? sprintf("simplification E_{sim} %s %%%%", p) : \
             a eq "unmarked" ? "unmarked original (control)" : a
label(r, z) = z eq "nan" ? sprintf("%.2f  (unreadable)", r) : sprintf("%.2f  z %.1f", r, z + 0)
lvl(s) = s[1:strstrt(s, ":") - 1]
ncoef(s) = s[strstrt(s, ":") + 1:]

set xrange [-0.5:nmeshes - 0.5]
set yrange [-0.5:ncells - 0.5]
unset xtics
set x2tics out scale 0 font "Sans,10" ()
do for [i = 1:nmeshes] { set x2tics add (sprintf("%s\nlevel %s, %s coeff.", word(meshes, i), lvl(word(levels, i)), ncoef(word(levels, i))) i - 1) }
set ytics out scale 0 ()
do for [i = 1:ncells] {
  c = word(cells, i)
  set ytics add (cell(c[1:strstrt(c, "|") - 1], c[strstrt(c, "|") + 1:]) ncells - i)
}
set xlabel sprintf("mesh (marked at its default level), %d keys exp:liris:0…%d", nkeys, nkeys - 1)
set ylabel "attack cell (benchmark parameters)"
set cblabel "detection rate (fraction of the keys detected)"
set cbrange [0:1]
set palette defined (0 "#d73027", 0.5 "#fee08b", 1 "#1a9850")
set tics nomirror
unset xtics

plot file skip 1 using (col($0)):(row($0)):6 with image notitle, \
     '' skip 1 using (col($0)):(row($0)):(label($6, strcol(7))) with labels font "Sans,9" notitle
