set terminal pngcairo size 800,500 font 'Sans,11'
set output 'sensitivity_tornado.png'
set termoption noenhanced
set grid x
set style fill solid 0.7
unset key
set title 'Local elasticities d ln J / d ln k at the analysed gains (by magnitude)'
set xlabel 'elasticity'
set ytics nomirror
set yrange [-0.7:5.7]
set label 1 'not available: the forward-mode derivatives disagree with central differences\n(saturated or chattering runs; sensitivity.json, local.not_available)' at graph 0.5,0.5 center
set xrange [-1:1]
unset ytics
plot -10 notitle
