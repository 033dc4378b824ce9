window.addEventListener('load',function(){setTimeout(function(){
var out={errors:window.__errors,checks:{}};
try{
var nav=performance.getEntriesByType('navigation')[0];
out.dom_content_loaded_ms=nav.domContentLoadedEventEnd;out.load_ms=nav.loadEventEnd||performance.now();
var tbody=document.querySelector('#logs tbody');
function vis(){return Array.prototype.filter.call(tbody.rows,function(r){return r.style.display!=='none';});}
function col(i){return vis().map(function(r){return r.cells[i].getAttribute('data-v');});}
function num(v){return v===''?Infinity:(v==='inf'?1e308:parseFloat(v));}
var heads=document.querySelectorAll('#logs th');
var iSamples=-1,iName=0;for(var i=0;i<heads.length;i++){if(heads[i].textContent.indexOf('samples')===0)iSamples=i;}
out.rows=tbody.rows.length;
var t0=performance.now();heads[iSamples].click();out.sort_ms=performance.now()-t0;
var a=col(iSamples).map(num);out.checks.sort_ascending=a.every(function(v,k){return k===0||a[k-1]<=v;});
heads[iSamples].click();var d=col(iSamples).map(num);
out.checks.sort_descending=d.every(function(v,k){return k===0||d[k-1]>=v;})&&heads[iSamples].classList.contains('desc');
heads[iName].click();var n=col(iName);var s=n.slice().sort(function(x,y){x=x.toLowerCase();y=y.toLowerCase();return x<y?-1:x>y?1:0;});
out.checks.sort_by_name=JSON.stringify(n)===JSON.stringify(s);
var box=document.getElementById('filter');var target=n[Math.floor(n.length/2)];
box.value=target;box.dispatchEvent(new Event('input'));
var shown=vis();out.checks.filter_one=shown.length>=1&&shown.every(function(r){return r.getAttribute('data-q').indexOf(target.toLowerCase())>=0;})
 &&document.getElementById('shown').textContent===String(shown.length);
box.value='';box.dispatchEvent(new Event('input'));out.checks.filter_cleared=vis().length===tbody.rows.length;
var sel=document.getElementById('status');var want=EXPECT_STATUS;
if(want){sel.value=want;sel.dispatchEvent(new Event('change'));
 out.checks.status_menu=vis().length===EXPECT_STATUS_COUNT&&vis().every(function(r){return r.getAttribute('data-status')===want;});
 sel.value='';sel.dispatchEvent(new Event('change'));}
out.checks.rows_all_present=tbody.rows.length===EXPECT_ROWS;
out.checks.strips_present=document.querySelectorAll('#logs svg.strip polyline').length+
 document.querySelectorAll('#logs td[data-strip]').length>=EXPECT_STRIPS;
var last=tbody.rows[tbody.rows.length-1];
if(last){last.scrollIntoView();}
}catch(e){out.errors.push('selftest: '+e);}
setTimeout(function(){
 try{var cell=last?last.cells[1]:null;
  out.checks.strip_drawn_when_scrolled_to=!cell||(!cell.hasAttribute('data-strip')&&(!EXPECT_STRIPS||!!cell.querySelector('svg')));
 }catch(e){out.errors.push('selftest: '+e);}
 var pre=document.createElement('pre');pre.id='selftest-result';pre.textContent=JSON.stringify(out);document.body.appendChild(pre);
},500);
},0);});
